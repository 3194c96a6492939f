//! The native half of the Python package `subdiff` (`subdiff._native`): thin PyO3 wrappers
//! over the workspace's crates, numpy arrays in and out. The Python half (`python/subdiff`)
//! loads MuJoCo from the `mujoco` package before importing this module, so that both share one
//! library, and re-exports these classes:
//!
//! - [`pool::PyRolloutPool`] (`subdiff.RolloutPool`): batched MuJoCo rollouts from a state
//!   vector, released from the GIL while they run;
//! - [`mppi::PyMppi`] (`subdiff.Mppi`): MPPI over Python callables, in pytorch_mppi's
//!   calling convention, or over whole control sequences;
//! - [`task::PyTask`] and [`task::PySimulator`] (`subdiff.Task`, `subdiff.Simulator`): the
//!   rope and the notebook, their test pairs, and one simulation stepped by gripper
//!   displacements, under the Gymnasium environments of `subdiff.envs`;
//! - [`planner::PyPlanner`] (`subdiff.Planner`): a planner over the shipped models, fed
//!   observed keypoints (fitted to a full state each step).

use pyo3::prelude::*;

mod errors;
mod mppi;
mod planner;
mod pool;
mod task;

/// The version of the MuJoCo library this module runs on (`mj_versionString`).
#[pyfunction]
fn mujoco_version() -> &'static str {
    subdiff_dynamics::mujoco_version()
}

/// The kernel level of the networks' matrix products in this build on this CPU
/// (`subdiff_nn::KernelLevel`): `x86-64-v3` on every x86-64 CPU with AVX2 and FMA unless the
/// package was built with `SUBDIFF_KERNELS=x86-64-v4`, whose kernels run on CPUs with AVX-512.
#[pyfunction]
fn kernels() -> &'static str {
    subdiff_nn::KernelLevel::detect().name()
}

#[pymodule]
#[pyo3(name = "_native")]
fn subdiff_native(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_function(wrap_pyfunction!(mujoco_version, module)?)?;
    module.add_function(wrap_pyfunction!(kernels, module)?)?;
    module.add_class::<pool::PyRolloutPool>()?;
    module.add_class::<mppi::PyMppi>()?;
    module.add_class::<task::PyTask>()?;
    module.add_class::<task::PySimulator>()?;
    module.add_class::<planner::PyPlanner>()?;
    Ok(())
}
