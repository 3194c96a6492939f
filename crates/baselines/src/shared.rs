//! What both baselines' models share: the U-Net's widths and the normalisers of what they read
//! and write (keypoints, gripper, actions; fit on the training trajectories by their range).

use std::collections::BTreeMap;

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};
use subdiff_dataset::Dataset;
use subdiff_nn::{NnError, Normalizer};

use crate::error::{BaselineError, Result};

/// A temporal U-Net's widths (its inputs follow from the method and the task).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UnetWidths {
    /// Channels of the first level (32, the diffuser's).
    pub dim: usize,
    /// Channel multipliers per level ((1, 2, 4): each level halves the positions).
    pub dim_mults: Vec<usize>,
    /// Convolution kernel (5).
    pub kernel: usize,
    /// GroupNorm groups (8).
    pub groups: usize,
}

impl Default for UnetWidths {
    fn default() -> Self {
        Self {
            dim: 32,
            dim_mults: vec![1, 2, 4],
            kernel: 5,
            groups: 8,
        }
    }
}

/// The normalisers of what a baseline reads and writes.
#[derive(Debug, Clone, PartialEq)]
pub struct Normalizers {
    /// Keypoints (of the observations, the states and the goal), D.
    pub keypoints: Normalizer,
    /// The gripper's position, 3.
    pub gripper: Normalizer,
    /// The actions, 3.
    pub action: Normalizer,
}

impl Normalizers {
    pub(crate) const NAMES: [&'static str; 3] = ["keypoints", "gripper", "action"];

    /// Fit by their range on the trajectories `ids` of `dataset`.
    pub fn fit(dataset: &Dataset, ids: &[usize]) -> Self {
        let (d, t) = (dataset.num_keypoints() * 3, dataset.steps());
        let states = ids
            .iter()
            .flat_map(|&i| (0..=t).map(move |s| dataset.state(i, s)));
        let grippers = ids.iter().flat_map(|&i| dataset.gripper(i).chunks_exact(3));
        let actions = ids.iter().flat_map(|&i| dataset.actions(i).chunks_exact(3));
        Self {
            keypoints: Normalizer::fit_range(states, d, 1e-3),
            gripper: Normalizer::fit_range(grippers, 3, 1e-3),
            action: Normalizer::fit_range(actions, 3, 1e-4),
        }
    }

    /// Checks the sizes: 3 gripper and action values.
    pub(crate) fn check(&self) -> Result<()> {
        if self.gripper.dim() != 3 || self.action.dim() != 3 {
            return Err(BaselineError::Config(format!(
                "normalisers of {} and {} values for the gripper and the action (want 3)",
                self.gripper.dim(),
                self.action.dim()
            )));
        }
        Ok(())
    }

    /// Their tensors, under `keypoints.*`, `gripper.*` and `action.*`.
    pub(crate) fn named_tensors(&self, device: &Device) -> Result<Vec<(String, Tensor)>> {
        let mut tensors = Vec::new();
        for (name, n) in Self::NAMES
            .iter()
            .zip([&self.keypoints, &self.gripper, &self.action])
        {
            tensors.extend(n.named_tensors_as(name, device)?);
        }
        Ok(tensors)
    }

    /// The normalisers saved by [`Self::named_tensors`].
    pub(crate) fn from_named(tensors: &BTreeMap<String, Tensor>) -> Result<Self, NnError> {
        let [keypoints, gripper, action] =
            Self::NAMES.map(|name| Normalizer::from_named_as(tensors, name));
        Ok(Self {
            keypoints: keypoints?,
            gripper: gripper?,
            action: action?,
        })
    }
}
