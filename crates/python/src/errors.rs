//! Rust errors as Python exceptions: bad input (shapes, configs, states, a model that does not
//! load) is a `ValueError`; a simulation that diverged, all samples infeasible or a failed
//! allocation a `RuntimeError`; an exception raised by the caller's own callable comes back
//! unchanged.

use pyo3::PyErr;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use subdiff_dynamics::DynamicsError;
use subdiff_mppi::MppiError;
use subdiff_tasks::TaskError;

/// A dynamics error as the exception a Python user expects.
pub fn dynamics(err: DynamicsError) -> PyErr {
    match err {
        DynamicsError::Shape { .. }
        | DynamicsError::Config(_)
        | DynamicsError::Restore(_)
        | DynamicsError::ForeignState { .. }
        | DynamicsError::Model { .. }
        | DynamicsError::Load { .. } => PyValueError::new_err(err.to_string()),
        _ => PyRuntimeError::new_err(err.to_string()),
    }
}

/// An MPPI error; the caller's own exception if their callable raised one.
pub fn mppi(err: MppiError) -> PyErr {
    match err {
        MppiError::Evaluation(inner) => match inner.downcast::<PyErr>() {
            Ok(raised) => *raised,
            Err(other) => PyValueError::new_err(other.to_string()),
        },
        MppiError::AllSamplesInfeasible { .. } => PyRuntimeError::new_err(err.to_string()),
        _ => PyValueError::new_err(err.to_string()),
    }
}

/// A task error: a simulation that diverged is a `RuntimeError`, anything else (an unknown
/// task, a malformed test set, a script that cannot be played) a `ValueError`.
pub fn task(err: TaskError) -> PyErr {
    match err {
        TaskError::Dynamics(inner) => dynamics(inner),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// An error of the experiment layer (an unknown method, a bad config, models that are missing
/// or made for another task) as a `ValueError`, its causes on one line.
pub fn experiment(err: anyhow::Error) -> PyErr {
    PyValueError::new_err(format!("{err:#}"))
}
