//! The control u: the change in gripper position over one control step (the paper's u).
//!
//! One control step spans [`ControlConfig::substeps`] physics steps. Across them the gripper's
//! mocap target moves linearly from its position p to p + u (substep j of S sets p + u·j/S),
//! so the equality constraint never sees a jump. |u| is bounded by
//! [`ControlConfig::max_delta`]: a longer u is scaled down to that length, keeping its direction.

use mujoco_rs::prelude::{MjData, MjModel, MjtWarning};

use crate::error::{DivergenceCause, DynamicsError, Result};
use crate::model::Model;
use crate::observation;

/// Physics data shared by the simulator and the rollout workers.
pub(crate) type Data = MjData<std::sync::Arc<MjModel>>;

/// How one control maps onto physics steps.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlConfig {
    /// Physics steps per control step (default 10). With the models' timestep of 0.002 s, a
    /// control step lasts 20 ms. Raising it makes each control step longer and costlier.
    pub substeps: usize,
    /// Largest gripper displacement per control step, in metres (default 0.02, i.e. 1 m/s at
    /// the default period). Raising it lets the gripper move faster.
    pub max_delta: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            substeps: 10,
            max_delta: 0.02,
        }
    }
}

impl ControlConfig {
    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        if self.substeps == 0 {
            return Err(DynamicsError::Config("substeps must be at least 1".into()));
        }
        if !(self.max_delta.is_finite() && self.max_delta > 0.0) {
            return Err(DynamicsError::Config(format!(
                "max_delta must be positive and finite, got {}",
                self.max_delta
            )));
        }
        Ok(())
    }

    /// The control actually applied for `u`: `u` scaled down to length `max_delta` if longer.
    pub fn clamp(&self, u: [f64; 3]) -> [f64; 3] {
        let norm = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        if norm <= self.max_delta {
            return u;
        }
        let scale = self.max_delta / norm;
        u.map(|x| x * scale)
    }
}

/// Advances `data` by one control step; returns the applied (clamped) control.
///
/// On return, positions (keypoints, gripper) are those of the new state. A non-finite `u` is
/// refused before any physics step.
pub(crate) fn advance(
    model: &Model,
    data: &mut Data,
    u: [f64; 3],
) -> Result<[f64; 3], DivergenceCause> {
    if !u.iter().all(|x| x.is_finite()) {
        return Err(DivergenceCause::NonFiniteControl);
    }
    let control = model.control();
    let u = control.clamp(u);
    let mocap = model.gripper_mocap();
    let start = data.mocap_pos()[mocap];
    for warning in data.warning_mut().iter_mut() {
        warning.number = 0;
    }
    let substeps = control.substeps;
    for j in 1..=substeps {
        let fraction = j as f64 / substeps as f64;
        data.mocap_pos_mut()[mocap] = std::array::from_fn(|c| start[c] + fraction * u[c]);
        data.step();
        if let Some(name) = raised_warning(data) {
            return Err(DivergenceCause::Warning(name));
        }
    }
    // mj_step leaves the kinematics of the state before its last integration; refresh them so
    // that the readout matches the new qpos. This writes no part of the physics state.
    data.kinematics();
    if !observation::is_finite(model, data) {
        return Err(DivergenceCause::NonFiniteState);
    }
    Ok(u)
}

/// The first MuJoCo warning raised since the counters were cleared.
fn raised_warning(data: &Data) -> Option<&'static str> {
    const NAMES: [&str; MjtWarning::mjNWARNING as usize] = [
        "INERTIA (bad inertia)",
        "CONTACTFULL (too many contacts)",
        "CNSTRFULL (too many constraints)",
        "BADQPOS (NaN, Inf or huge value in qpos)",
        "BADQVEL (NaN, Inf or huge value in qvel)",
        "BADQACC (NaN, Inf or huge value in qacc)",
        "BADCTRL (NaN, Inf or huge value in ctrl)",
    ];
    data.warning()
        .iter()
        .zip(NAMES)
        .find_map(|(warning, name)| (warning.number > 0).then_some(name))
}
