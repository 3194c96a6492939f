//! `Observation`: what planners and networks see of the physics.

use crate::model::{Data, Model};

/// The object keypoints o (`[K,3]`) and the gripper position r (`[3]`), in metres, world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Keypoint positions, in the order `k0`, `k1`, …
    pub keypoints: Vec<[f64; 3]>,
    /// The gripper's (mocap target) position.
    pub gripper: [f64; 3],
}

impl Observation {
    /// The keypoints as one flat `[K*3]` vector (the paper's stacked object state).
    pub fn stacked_keypoints(&self) -> Vec<f64> {
        self.keypoints.iter().flatten().copied().collect()
    }
}

/// Writes the keypoints (`[K*3]`) and the gripper (`[3]`) of `data` into the two slices.
pub(crate) fn read_into(model: &Model, data: &Data, keypoints: &mut [f64], gripper: &mut [f64]) {
    let site_xpos = data.site_xpos();
    for (out, &site) in keypoints.chunks_exact_mut(3).zip(model.keypoint_sites()) {
        out.copy_from_slice(&site_xpos[site]);
    }
    gripper.copy_from_slice(&data.mocap_pos()[model.gripper_mocap()]);
}

/// Reads an [`Observation`] from `data`.
pub(crate) fn read(model: &Model, data: &Data) -> Observation {
    let site_xpos = data.site_xpos();
    Observation {
        keypoints: model
            .keypoint_sites()
            .iter()
            .map(|&site| site_xpos[site])
            .collect(),
        gripper: data.mocap_pos()[model.gripper_mocap()],
    }
}

/// Whether every keypoint and the gripper position of `data` are finite.
pub(crate) fn is_finite(model: &Model, data: &Data) -> bool {
    let site_xpos = data.site_xpos();
    let keypoints = model
        .keypoint_sites()
        .iter()
        .flat_map(|&site| site_xpos[site]);
    let gripper = data.mocap_pos()[model.gripper_mocap()];
    keypoints.chain(gripper).all(f64::is_finite)
}
