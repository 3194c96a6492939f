//! One control step of the physics ([`crate::control`]): the gripper's mocap target moved
//! along u over the substeps, each MuJoCo warning and the new state's readout checked.

use mujoco_rs::prelude::MjtWarning;

use crate::error::DivergenceCause;
use crate::model::{Data, Model};
use crate::observation;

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
