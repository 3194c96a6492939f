//! `subdiff.RolloutPool`: K control sequences from one MuJoCo state, simulated in parallel.

use std::path::PathBuf;

use numpy::{
    AllowTypeChange, PyArray, PyArray4, PyArrayLike1, PyArrayLike3, PyArrayMethods,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use subdiff_dynamics::{ControlConfig, Model, PhysicsState, RolloutPool, Rollouts};

use crate::errors;

/// A pool of MuJoCo workers over one model.
///
/// `RolloutPool(model_xml, threads=0, substeps=10, max_delta=0.02)`: `model_xml` is an MJCF
/// file's path (a `str` or any `os.PathLike`) or the MJCF text itself (a `str` whose first
/// non-blank character is `<`, as every XML document's is); the model needs a mocap
/// body `gripper` and keypoint sites `k0`, `k1`, …. `threads=0` takes one per core. A control
/// is a gripper displacement in metres over one control step of `substeps` physics steps,
/// scaled down to at most `max_delta` long, as the simulator applies it.
#[pyclass(name = "RolloutPool", module = "subdiff", frozen)]
pub struct PyRolloutPool {
    pool: RolloutPool,
}

#[pymethods]
impl PyRolloutPool {
    #[new]
    #[pyo3(signature = (model_xml, threads = 0, substeps = 10, max_delta = 0.02))]
    fn new(
        model_xml: &Bound<'_, PyAny>,
        threads: usize,
        substeps: usize,
        max_delta: f64,
    ) -> PyResult<Self> {
        let control = ControlConfig {
            substeps,
            max_delta,
        };
        let model = match model_xml.extract::<String>() {
            Ok(text) if text.trim_start().starts_with('<') => Model::from_xml_str(&text, control),
            _ => Model::from_xml_path(&model_xml.extract::<PathBuf>()?, control),
        }
        .map_err(errors::dynamics)?;
        let pool = RolloutPool::new(&model, threads).map_err(errors::dynamics)?;
        Ok(Self { pool })
    }

    /// Keypoints `[K, H, num_keypoints, 3]` (metres) after each control step of each
    /// sequence of `controls` `[K, H, 3]`, from `state`: the model's `mjSTATE_INTEGRATION`
    /// state vector, as `mujoco.mj_getState` writes it. A rollout that diverges is NaN from
    /// the step it diverged on. The GIL is released while the pool runs.
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        state: PyArrayLike1<'py, f64, AllowTypeChange>,
        controls: PyArrayLike3<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray4<f64>>> {
        let model = self.pool.model();
        let start =
            PhysicsState::from_values(model, state.as_slice()?).map_err(errors::dynamics)?;
        let &[samples, horizon, dim] = controls.shape() else {
            unreachable!("a 3-D array has three dimensions")
        };
        if dim != 3 {
            return Err(PyValueError::new_err(format!(
                "controls must have shape [K, H, 3] (gripper displacements), got {:?}",
                controls.shape()
            )));
        }
        let controls = controls.to_vec()?;
        let num_keypoints = model.num_keypoints();
        let mut out = Rollouts::new(samples, horizon, num_keypoints);
        py.detach(|| self.pool.rollout(&start, &controls, &mut out))
            .map_err(errors::dynamics)?;
        PyArray::from_slice(py, out.keypoints()).reshape([samples, horizon, num_keypoints, 3])
    }

    /// The number of keypoints of the model.
    #[getter]
    fn num_keypoints(&self) -> usize {
        self.pool.model().num_keypoints()
    }

    /// The length of the model's `mjSTATE_INTEGRATION` state vector.
    #[getter]
    fn state_size(&self) -> usize {
        self.pool.model().state_size()
    }

    /// The number of worker threads.
    #[getter]
    fn threads(&self) -> usize {
        self.pool.num_threads()
    }

    fn __repr__(&self) -> String {
        format!(
            "RolloutPool({:?}, threads={}, keypoints={})",
            self.pool.model().source_name(),
            self.pool.num_threads(),
            self.pool.model().num_keypoints()
        )
    }
}
