//! `subdiff.Task` and `subdiff.Simulator`: the rope and the notebook as the workspace defines
//! them (model, control, episode limit, seeded starts, test pairs), and one simulation stepped
//! by gripper displacements. The Gymnasium environments (`subdiff.envs`) are built on these.

use std::sync::Arc;

use numpy::{
    AllowTypeChange, PyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2, PyArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use subdiff_dynamics::{PhysicsState, Simulator};
use subdiff_tasks::{MAX_START_STEPS, Script, Task, TestSet, task_by_name};

use crate::errors;

/// A manipulation task of the paper: `Task("rope")` or `Task("notebook")`.
#[pyclass(name = "Task", module = "subdiff", frozen)]
pub struct PyTask {
    task: Arc<dyn Task>,
}

#[pymethods]
impl PyTask {
    #[new]
    fn new(name: &str) -> PyResult<Self> {
        let task = task_by_name(name).map_err(errors::task)?;
        Ok(Self { task: task.into() })
    }

    /// The task's name.
    #[getter]
    fn name(&self) -> &'static str {
        self.task.name()
    }

    /// The episode limit, control steps (the paper: 200 for the rope, 350 for the notebook).
    #[getter]
    fn episode_limit(&self) -> usize {
        self.task.episode_limit()
    }

    /// The number of keypoints K of the object state.
    #[getter]
    fn num_keypoints(&self) -> usize {
        self.task.model().num_keypoints()
    }

    /// The length of the `mjSTATE_INTEGRATION` state vector.
    #[getter]
    fn state_size(&self) -> usize {
        self.task.model().state_size()
    }

    /// The longest gripper displacement of one control step, metres (longer ones are scaled
    /// down to it).
    #[getter]
    fn max_delta(&self) -> f64 {
        self.task.model().control().max_delta
    }

    /// Physics steps per control step.
    #[getter]
    fn substeps(&self) -> usize {
        self.task.model().control().substeps
    }

    /// The duration of one control step, seconds.
    #[getter]
    fn control_period(&self) -> f64 {
        self.task.model().control_period()
    }

    /// The MJCF file of the task's model.
    #[getter]
    fn model_path(&self) -> &str {
        self.task.model().source_name()
    }

    /// The box the random policy sends the gripper in, `(min [3], max [3])`, metres.
    #[getter]
    fn workspace(&self) -> ([f64; 3], [f64; 3]) {
        let workspace = self.task.workspace();
        (workspace.min, workspace.max)
    }

    /// Whether the random policy may send the gripper to `point` `[3]` of the workspace (the
    /// rope: within reach of its anchor, which it cannot stretch past).
    fn accepts_target(&self, point: [f64; 3]) -> bool {
        self.task.accepts_target(point)
    }

    /// The start state of a fresh episode with this seed (the model's initial state with the
    /// obstacles the seed places), as a state vector.
    fn start_state<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (state, _) = self.task.reset(seed).map_err(errors::task)?;
        Ok(PyArray::from_slice(py, state.as_slice()))
    }

    /// The names of a test set's pairs: `set` is `authored` (the 10 pairs of Table 1),
    /// `validation`, `50` (the statistics set) or `obstacles`.
    #[pyo3(signature = (set = "authored"))]
    fn pairs(&self, set: &str) -> PyResult<Vec<String>> {
        Ok(self
            .test_set(set)?
            .pairs
            .into_iter()
            .map(|p| p.name)
            .collect())
    }

    /// A test pair's episode: `{"name", "seed", "start" (state vector), "goal" ([K, 3])}`.
    #[pyo3(signature = (name, set = "authored"))]
    fn pair<'py>(&self, py: Python<'py>, name: &str, set: &str) -> PyResult<Bound<'py, PyDict>> {
        let test_set = self.test_set(set)?;
        let Some(pair) = test_set.pairs.iter().find(|p| p.name == name) else {
            let names: Vec<&str> = test_set.pairs.iter().map(|p| p.name.as_str()).collect();
            return Err(PyValueError::new_err(format!(
                "the {set} set of the {} task has no pair `{name}` (its pairs: {})",
                self.task.name(),
                names.join(", ")
            )));
        };
        let episode = self.task.episode(pair).map_err(errors::task)?;
        let dict = PyDict::new(py);
        dict.set_item("name", &episode.name)?;
        dict.set_item("seed", episode.seed)?;
        dict.set_item("start", PyArray::from_slice(py, episode.start.as_slice()))?;
        dict.set_item("goal", keypoint_array(py, &episode.goal)?)?;
        Ok(dict)
    }

    /// The state vector whose keypoints best match `keypoints` `[K, 3]` with the gripper at
    /// `gripper` `[3]`, at rest (a state estimator's output made a full state), fitted from
    /// the state vector `initial` (default: the seed-0 start); returns `(state, rms)`, the
    /// fit's RMS keypoint residual in metres.
    #[pyo3(signature = (keypoints, gripper, initial = None))]
    fn fit_state<'py>(
        &self,
        py: Python<'py>,
        keypoints: PyArrayLike2<'py, f64, AllowTypeChange>,
        gripper: [f64; 3],
        initial: Option<PyArrayLike1<'py, f64, AllowTypeChange>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let initial = initial
            .map(|values| {
                PhysicsState::from_values(self.task.model(), values.as_slice()?)
                    .map_err(errors::dynamics)
            })
            .transpose()?;
        let (state, fit) = self
            .task
            .fit_state(&keypoints.to_vec()?, gripper, initial.as_ref())
            .map_err(errors::task)?;
        Ok((PyArray::from_slice(py, state.as_slice()), fit.rms))
    }

    /// A simulation of the task's model at its initial state.
    fn simulator(&self) -> PyResult<PySimulator> {
        let sim = Simulator::new(self.task.model()).map_err(errors::dynamics)?;
        Ok(PySimulator { sim })
    }

    fn __repr__(&self) -> String {
        format!("Task({:?})", self.task.name())
    }
}

impl PyTask {
    fn test_set(&self, set: &str) -> PyResult<TestSet> {
        let path = match set {
            "authored" => self.task.test_set_path(),
            "validation" => self.task.validation_set_path(),
            "50" => self.task.statistics_set_path(),
            "obstacles" => self.task.obstacle_set_path(false),
            other => {
                return Err(PyValueError::new_err(format!(
                    "unknown test set `{other}` (authored, validation, 50, obstacles)"
                )));
            }
        };
        TestSet::read(path, &*self.task).map_err(errors::task)
    }
}

/// One simulation of a task's model, stepped by gripper displacements (metres per control
/// step, scaled down to the task's `max_delta`).
#[pyclass(name = "Simulator", module = "subdiff")]
pub struct PySimulator {
    sim: Simulator,
}

#[pymethods]
impl PySimulator {
    /// The full state vector (`mjSTATE_INTEGRATION`).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray::from_slice(py, self.sim.state().as_slice())
    }

    /// Restores a state vector of this model.
    fn set_state(&mut self, state: PyArrayLike1<'_, f64, AllowTypeChange>) -> PyResult<()> {
        let state = PhysicsState::from_values(self.sim.model(), state.as_slice()?)
            .map_err(errors::dynamics)?;
        self.sim.restore(&state).map_err(errors::dynamics)
    }

    /// Applies one control u `[3]` and returns the control applied (scaled down if longer
    /// than `max_delta`). A NaN control is a `ValueError`; a simulation that diverges a
    /// `RuntimeError` (restore a state before stepping again).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let u: [f64; 3] = u.as_slice()?.try_into().map_err(|_| {
            PyValueError::new_err(format!(
                "a control is a gripper displacement of 3 values, got {}",
                u.len().unwrap_or(0)
            ))
        })?;
        if !u.iter().all(|x| x.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "the control {u:?} is not finite"
            )));
        }
        let applied = self.sim.step(u).map_err(errors::dynamics)?;
        Ok(PyArray::from_slice(py, &applied))
    }

    /// Moves the gripper straight to each waypoint `[n, 3]` in turn at full speed, then holds
    /// it still for `settle` steps; returns the control steps played.
    #[pyo3(signature = (waypoints, settle = 0))]
    fn play(&mut self, waypoints: Vec<[f64; 3]>, settle: usize) -> PyResult<usize> {
        let script = Script { waypoints, settle };
        script
            .play("waypoints", &mut self.sim, MAX_START_STEPS)
            .map_err(errors::task)
    }

    /// The keypoints now, `[K, 3]` metres.
    #[getter]
    fn keypoints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        keypoint_array(py, &self.sim.observe().stacked_keypoints())
    }

    /// The gripper's position now, `[3]` metres.
    #[getter]
    fn gripper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray::from_slice(py, &self.sim.observe().gripper)
    }

    /// The simulated time, seconds.
    #[getter]
    fn time(&self) -> f64 {
        self.sim.time()
    }
}

/// Stacked keypoints `[K * 3]` as a `[K, 3]` array.
fn keypoint_array<'py>(py: Python<'py>, stacked: &[f64]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray::from_slice(py, stacked).reshape([stacked.len() / 3, 3])
}
