//! `subdiff.Planner`: a planner of the evaluation (MPPI alone, the Subgoal Diffuser, …) fed
//! observed keypoints, as a state estimator would feed it on a real robot.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::{
    AllowTypeChange, PyArray, PyArrayLike1, PyArrayLike2, PyArrayMethods, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use subdiff_dynamics::{Observation, Simulator};
use subdiff_experiment::Variant;
use subdiff_planner::Method;
use subdiff_tasks::{Episode, Planner, Task, task_by_name};

use crate::errors;

/// A closed-loop planner over a task's shipped models.
///
/// `Planner.load(task, method, models=None, config=None, threads=0)`: `method` is a row of
/// Table 1 as the command line's `table` names it (`subgoal-diffuser`, `mppi`,
/// `diffusion-policy`, `decision-diffuser`, `straight-line`, or an ablation such as
/// `no-redistribution`), built by the same rule: `models` a folder of trained models (default:
/// the row's shipped ones, `assets/checkpoints/<task>` or its folder there), refused if made
/// for another task; `config` a planner config TOML (default: the project's chosen one,
/// `assets/configs/planner.toml`, with a task's own settings of the Subgoal Diffuser,
/// `planner-<task>.toml`, read over it), an ablation's own file read over either. Then
/// `reset(goal)` and, every control step, `plan(keypoints, gripper)`: the planner rolls out
/// from a full MuJoCo state, fitted to the keypoints (from the previous step's fit).
#[pyclass(name = "Planner", module = "subdiff", unsendable)]
pub struct PyPlanner {
    task: Arc<dyn Task>,
    planner: Box<dyn Planner>,
    goal: Vec<f64>,
    /// The previous step's fitted state, from which the next fit starts (`None` before reset).
    fitted: Option<Simulator>,
    chain: Vec<Vec<f64>>,
    step: usize,
}

#[pymethods]
impl PyPlanner {
    #[staticmethod]
    #[pyo3(signature = (task, method, models = None, config = None, threads = 0))]
    fn load(
        task: &str,
        method: &str,
        models: Option<PathBuf>,
        config: Option<PathBuf>,
        threads: usize,
    ) -> PyResult<Self> {
        let task: Arc<dyn Task> = task_by_name(task).map_err(errors::task)?.into();
        let variant = Variant::by_name(method).map_err(errors::experiment)?;
        if variant.method == Method::Oracle {
            return Err(PyValueError::new_err(
                "the oracle reads a test pair's own goal script: it cannot plan from keypoints",
            ));
        }
        let models = models.unwrap_or_else(|| variant.models(task.name()));
        let config = match config {
            Some(path) => variant.config(&[path]),
            None => variant.chosen_config(task.name()),
        }
        .map_err(errors::experiment)?;
        let planner =
            subdiff_experiment::planner(task.as_ref(), variant.method, &config, &models, threads)
                .map_err(errors::experiment)?;
        Ok(Self {
            task,
            planner,
            goal: Vec::new(),
            fitted: None,
            chain: Vec::new(),
            step: 0,
        })
    }

    /// Starts an episode towards `goal` (keypoints `[K, 3]`, metres) in the task's scene of
    /// `seed` (its obstacles; the planner's sampling streams derive from it too).
    #[pyo3(signature = (goal, seed = 0))]
    fn reset(&mut self, goal: PyArrayLike2<'_, f64, AllowTypeChange>, seed: u64) -> PyResult<()> {
        let k = self.task.model().num_keypoints();
        if goal.shape() != [k, 3] {
            return Err(PyValueError::new_err(format!(
                "the goal must be keypoints [{k}, 3], got shape {:?}",
                goal.shape()
            )));
        }
        let goal = goal.to_vec()?;
        // The seed's scene, kept for the episode's fits: each starts from the previous one.
        let sim = self.task.start(seed).map_err(errors::task)?;
        let episode = Episode {
            name: "python".into(),
            seed,
            start: sim.state(),
            goal: goal.clone(),
            scene: sim.scene().map_err(errors::dynamics)?,
            limit: self.task.episode_limit(),
            goal_path: Vec::new(),
        };
        self.planner
            .reset(&episode)
            .map_err(|err| PyRuntimeError::new_err(format!("planner reset: {err}")))?;
        (self.goal, self.fitted, self.chain, self.step) = (goal, Some(sim), Vec::new(), 0);
        Ok(())
    }

    /// The command for the current control step from observed keypoints `[K, 3]` and gripper
    /// `[3]` (metres): `{"command" [3], "chain" [n, K, 3] (the subgoals still followed, the
    /// goal last; the goal alone for MPPI), "generated" (a chain was generated at this step),
    /// "fit_rms" (metres), "seconds"}`.
    fn plan<'py>(
        &mut self,
        py: Python<'py>,
        keypoints: PyArrayLike2<'py, f64, AllowTypeChange>,
        gripper: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let Some(sim) = self.fitted.as_mut() else {
            return Err(PyRuntimeError::new_err("call reset(goal) before plan"));
        };
        let k = self.task.model().num_keypoints();
        let gripper: [f64; 3] = gripper
            .as_slice()?
            .try_into()
            .map_err(|_| PyValueError::new_err("the gripper is a position of 3 values"))?;
        if keypoints.shape() != [k, 3] {
            return Err(PyValueError::new_err(format!(
                "keypoints must have shape [{k}, 3], got {:?}",
                keypoints.shape()
            )));
        }
        let stacked = keypoints.to_vec()?;
        // One simulator across the episode: each fit starts from the previous one.
        let fit = sim
            .fit_keypoints(&stacked, gripper)
            .map_err(errors::dynamics)?;
        let state = sim.state();
        let observation = Observation {
            keypoints: stacked
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2]])
                .collect(),
            gripper,
        };
        let planned = self
            .planner
            .plan(&observation, &state, self.step)
            .map_err(|err| {
                PyRuntimeError::new_err(format!("planner at step {}: {err}", self.step))
            })?;
        self.step += 1;
        let generated = planned.generation.is_some();
        if let Some(generation) = planned.generation {
            self.chain = generation.chain;
        }
        let followed: Vec<f64> = if planned.subgoals == 0 || self.chain.is_empty() {
            self.goal.clone()
        } else {
            let skip = self.chain.len().saturating_sub(planned.subgoals);
            self.chain[skip..].concat()
        };
        let dict = PyDict::new(py);
        dict.set_item("command", PyArray::from_slice(py, &planned.command))?;
        dict.set_item(
            "chain",
            PyArray::from_slice(py, &followed).reshape([followed.len() / (3 * k), k, 3])?,
        )?;
        dict.set_item("generated", generated)?;
        dict.set_item("fit_rms", fit.rms)?;
        dict.set_item("seconds", planned.elapsed.as_secs_f64())?;
        Ok(dict)
    }

    /// The planner's name.
    #[getter]
    fn name(&self) -> String {
        self.planner.name().to_string()
    }

    fn __repr__(&self) -> String {
        format!("Planner({:?}, {:?})", self.task.name(), self.planner.name())
    }
}
