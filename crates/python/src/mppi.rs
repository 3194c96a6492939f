//! `subdiff.Mppi`: the workspace's MPPI over Python callables.
//!
//! Two ways to give it the world:
//! - [`PyMppi::command`]: pytorch_mppi's convention, per-step batched callables
//!   `dynamics(states [K, nx], actions [K, nu]) -> states [K, nx]` and
//!   `running_cost(states [K, nx], actions [K, nu]) -> costs [K]` (of the state reached), plus
//!   an optional `terminal_cost(states [K, nx]) -> [K]`;
//! - [`PyMppi::command_rollouts`]: one call per iteration on whole sequences,
//!   `rollout_cost(state, controls [K, H, nu]) -> costs [K]` (a rollout pool, a learned model).
//!
//! An exception raised by a callable comes back unchanged; a sequence whose cost is NaN or
//! infinite gets no weight.

use numpy::{
    AllowTypeChange, PyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayLike1, PyArrayLike2,
    PyArrayMethods, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use subdiff_mppi::{BatchCost, Command, ControlBatch, EvalError, Mppi, MppiConfig};

use crate::errors;

/// Model predictive path integral control (Williams et al., 2016) as pytorch_mppi runs it.
///
/// The defaults are the paper's for a 3-D gripper displacement in metres: K = 80 samples,
/// H = 10 steps, Σ = 0.001·I, λ = 0.02, 5 iterations at the first command after a reset and
/// 2 after, controls bounded to ±0.02. `noise_sigma` is Σ's diagonal (one variance per control
/// dimension) or a diagonal matrix; its length is the control dimension nu. For nu ≠ 3 the
/// bounds default to none and `u_init` to zeros. `control_cost=True` adds pytorch_mppi's
/// λ Σₜ Uₜᵀ Σ⁻¹ εₜ term. The same `seed` gives the same commands.
#[pyclass(name = "Mppi", module = "subdiff")]
pub struct PyMppi {
    mppi: Mppi,
    last: Option<Command>,
}

#[pymethods]
impl PyMppi {
    #[new]
    #[pyo3(signature = (
        num_samples = 80, horizon = 10, noise_sigma = None, temperature = 0.02,
        first_iterations = 5, iterations = 2, u_min = None, u_max = None, u_init = None,
        u_per_command = 1, control_cost = false, seed = 0,
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_samples: usize,
        horizon: usize,
        noise_sigma: Option<&Bound<'_, PyAny>>,
        temperature: f64,
        first_iterations: usize,
        iterations: usize,
        u_min: Option<Vec<f64>>,
        u_max: Option<Vec<f64>>,
        u_init: Option<Vec<f64>>,
        u_per_command: usize,
        control_cost: bool,
        seed: u64,
    ) -> PyResult<Self> {
        let paper = MppiConfig::default();
        let noise_sigma = match noise_sigma {
            Some(sigma) => diagonal(sigma)?,
            None => paper.noise_sigma.clone(),
        };
        let du = noise_sigma.len();
        let paper_control = du == paper.control_dim();
        let or_default = |given: Option<Vec<f64>>, paper: &[f64], other: f64| {
            given.unwrap_or_else(|| {
                if paper_control {
                    paper.to_vec()
                } else {
                    vec![other; du]
                }
            })
        };
        let config = MppiConfig {
            num_samples,
            horizon,
            temperature,
            first_iterations,
            iterations,
            u_min: or_default(u_min, &paper.u_min, f64::NEG_INFINITY),
            u_max: or_default(u_max, &paper.u_max, f64::INFINITY),
            u_init: or_default(u_init, &paper.u_init, 0.0),
            noise_sigma,
            u_per_command,
            control_cost,
            seed,
        };
        let mppi = Mppi::new(config).map_err(errors::mppi)?;
        Ok(Self { mppi, last: None })
    }

    /// Optimises from `state` `[nx]` through the per-step callables and returns the next
    /// action `[nu]` (`[u_per_command, nu]` if more than one), then shifts the plan.
    #[pyo3(signature = (state, dynamics, running_cost, terminal_cost = None))]
    fn command<'py>(
        &mut self,
        py: Python<'py>,
        state: PyArrayLike1<'py, f64, AllowTypeChange>,
        dynamics: &Bound<'py, PyAny>,
        running_cost: &Bound<'py, PyAny>,
        terminal_cost: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let start = state.to_vec()?;
        let mut problem = PerStep {
            py,
            dynamics,
            running_cost,
            terminal_cost,
        };
        self.run(py, start.as_slice(), &mut problem)
    }

    /// Optimises from `state` (any object, passed through) with one call per iteration,
    /// `rollout_cost(state, controls [K, H, nu]) -> costs [K]`, and returns the next action as
    /// [`command`](Self::command) does.
    fn command_rollouts<'py>(
        &mut self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        rollout_cost: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let mut problem = Rollouts { py, rollout_cost };
        self.run(py, state, &mut problem)
    }

    /// Back to the state after construction: the plan at `u_init`, the next command a first
    /// one, the noise streams restarted.
    fn reset(&mut self) {
        self.mppi.reset();
        self.last = None;
    }

    /// The nominal control sequence `[H, nu]` (the plan the next command starts from).
    #[getter]
    fn nominal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let config = self.mppi.config();
        PyArray::from_slice(py, self.mppi.nominal()).reshape([config.horizon, config.control_dim()])
    }

    /// The last iteration's sampled sequences `[K, H, nu]`.
    #[getter]
    fn samples<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let batch = self.mppi.samples();
        PyArray::from_slice(py, batch.as_slice()).reshape(vec![
            batch.samples(),
            batch.horizon(),
            batch.dim(),
        ])
    }

    /// The last iteration's sample costs `[K]`.
    #[getter]
    fn costs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray::from_slice(py, self.mppi.costs())
    }

    /// The last iteration's sample weights `[K]` (summing to 1).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray::from_slice(py, self.mppi.weights())
    }

    /// How the last command went: `min_cost`, `mean_cost`, `effective_sample_size`,
    /// `infeasible_samples`, `iterations`; `None` before the first command.
    #[getter]
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(command) = &self.last else {
            return Ok(None);
        };
        let d = &command.diagnostics;
        let dict = PyDict::new(py);
        dict.set_item("min_cost", d.min_cost)?;
        dict.set_item("mean_cost", d.mean_cost)?;
        dict.set_item("effective_sample_size", d.effective_sample_size)?;
        dict.set_item("infeasible_samples", d.infeasible_samples)?;
        dict.set_item("iterations", d.iterations)?;
        Ok(Some(dict))
    }

    fn __repr__(&self) -> String {
        let c = self.mppi.config();
        format!(
            "Mppi(num_samples={}, horizon={}, noise_sigma={:?}, temperature={}, seed={})",
            c.num_samples, c.horizon, c.noise_sigma, c.temperature, c.seed
        )
    }
}

impl PyMppi {
    /// One command over `problem`, its actions shaped for Python.
    fn run<'py, S: ?Sized>(
        &mut self,
        py: Python<'py>,
        start: &S,
        problem: &mut impl BatchCost<S>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let command = self.mppi.command(start, problem).map_err(errors::mppi)?;
        let config = self.mppi.config();
        let shape = match config.u_per_command {
            1 => vec![config.control_dim()],
            n => vec![n, config.control_dim()],
        };
        let actions = PyArray::from_slice(py, &command.actions).reshape(shape)?;
        self.last = Some(command);
        Ok(actions)
    }
}

/// Σ's diagonal from a vector of variances or a diagonal matrix.
fn diagonal(sigma: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(vector) = sigma.extract::<PyArrayLike1<'_, f64, AllowTypeChange>>() {
        return Ok(vector.to_vec()?);
    }
    let matrix = sigma
        .extract::<PyArrayLike2<'_, f64, AllowTypeChange>>()
        .map_err(|_| {
            PyValueError::new_err(
                "noise_sigma must be a vector of variances or a diagonal covariance matrix",
            )
        })?;
    let matrix = matrix.as_array();
    let (rows, cols) = matrix.dim();
    let diagonal_only = matrix
        .indexed_iter()
        .all(|((i, j), value)| i == j || *value == 0.0);
    if rows != cols || !diagonal_only {
        return Err(PyValueError::new_err(format!(
            "noise_sigma must be diagonal (MPPI samples each control dimension independently), \
             got a {rows}×{cols} matrix with off-diagonal entries"
        )));
    }
    Ok(matrix.diag().to_vec())
}

/// Reads a callable's result as `[len]` costs and adds them to `costs`.
fn add_costs(costs: &mut [f64], result: &Bound<'_, PyAny>, name: &str) -> PyResult<()> {
    let values = result
        .extract::<PyArrayLike1<'_, f64, AllowTypeChange>>()
        .map_err(|err| PyValueError::new_err(format!("{name} must return costs [K]: {err}")))?;
    let values = values.as_array();
    if values.len() != costs.len() {
        return Err(PyValueError::new_err(format!(
            "{name} returned {} costs, expected K = {}",
            values.len(),
            costs.len()
        )));
    }
    for (cost, value) in costs.iter_mut().zip(values.iter()) {
        *cost += value;
    }
    Ok(())
}

/// pytorch_mppi's per-step callables as a [`BatchCost`].
struct PerStep<'a, 'py> {
    py: Python<'py>,
    dynamics: &'a Bound<'py, PyAny>,
    running_cost: &'a Bound<'py, PyAny>,
    terminal_cost: Option<&'a Bound<'py, PyAny>>,
}

impl PerStep<'_, '_> {
    fn evaluate_py(
        &self,
        start: &[f64],
        controls: &ControlBatch<'_>,
        costs: &mut [f64],
    ) -> PyResult<()> {
        let (samples, horizon, dim) = (controls.samples(), controls.horizon(), controls.dim());
        let tiled: Vec<f64> = start.repeat(samples);
        let mut states = PyArray::from_vec(self.py, tiled).reshape([samples, start.len()])?;
        costs.fill(0.0);
        let mut actions = vec![0.0; samples * dim];
        for t in 0..horizon {
            for (k, action) in actions.chunks_exact_mut(dim).enumerate() {
                action.copy_from_slice(&controls.sample(k)[t * dim..(t + 1) * dim]);
            }
            let actions = PyArray::from_slice(self.py, &actions).reshape([samples, dim])?;
            let next = self.dynamics.call1((states, actions.clone()))?;
            states = next_states(&next, samples, start.len())?;
            let running = self.running_cost.call1((states.clone(), actions))?;
            add_costs(costs, &running, "running_cost")?;
        }
        if let Some(terminal) = self.terminal_cost {
            add_costs(costs, &terminal.call1((states,))?, "terminal_cost")?;
        }
        Ok(())
    }
}

impl BatchCost<[f64]> for PerStep<'_, '_> {
    fn evaluate(
        &mut self,
        start: &[f64],
        controls: &ControlBatch<'_>,
        costs: &mut [f64],
    ) -> Result<(), EvalError> {
        self.evaluate_py(start, controls, costs).map_err(Into::into)
    }
}

/// The dynamics callable's result as `[K, nx]` float64 states.
fn next_states<'py>(
    next: &Bound<'py, PyAny>,
    samples: usize,
    nx: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let array = next
        .extract::<PyArrayLike2<'py, f64, AllowTypeChange>>()
        .map_err(|err| {
            PyValueError::new_err(format!("dynamics must return states [K, nx]: {err}"))
        })?;
    if array.shape() != [samples, nx] {
        return Err(PyValueError::new_err(format!(
            "dynamics returned states of shape {:?}, expected [K, nx] = [{samples}, {nx}]",
            array.shape()
        )));
    }
    let states: &Bound<'py, PyArray2<f64>> = &array;
    Ok(states.clone())
}

/// A whole-sequence cost callable as a [`BatchCost`].
struct Rollouts<'a, 'py> {
    py: Python<'py>,
    rollout_cost: &'a Bound<'py, PyAny>,
}

impl<'py> BatchCost<Bound<'py, PyAny>> for Rollouts<'_, 'py> {
    fn evaluate(
        &mut self,
        start: &Bound<'py, PyAny>,
        controls: &ControlBatch<'_>,
        costs: &mut [f64],
    ) -> Result<(), EvalError> {
        let mut evaluate = || -> PyResult<()> {
            let shape = [controls.samples(), controls.horizon(), controls.dim()];
            let batch = PyArray::from_slice(self.py, controls.as_slice()).reshape(shape)?;
            let result = self.rollout_cost.call1((start, batch))?;
            costs.fill(0.0);
            add_costs(costs, &result, "rollout_cost")
        };
        evaluate().map_err(Into::into)
    }
}
