//! What both baselines share: the U-Net's widths, the normalisers of what they read and write
//! (keypoints, gripper, actions; fit on the training trajectories by their range), and their
//! runs' checkpoints (save, read, export).

use std::collections::BTreeMap;
use std::path::Path;

use candle_core::{Device, Tensor};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use subdiff_dataset::Dataset;
use subdiff_nn::checkpoint::{self, Checkpoint, Origin};
use subdiff_nn::{Normalizer, Params, Training};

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
        let (d, t) = (dataset.num_keypoints() * 3, dataset.horizon());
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
    pub(crate) fn from_named(tensors: &BTreeMap<String, Tensor>) -> Result<Self, String> {
        let [keypoints, gripper, action] =
            Self::NAMES.map(|name| Normalizer::from_named_as(tensors, name));
        Ok(Self {
            keypoints: keypoints?,
            gripper: gripper?,
            action: action?,
        })
    }
}

/// A baseline's training run as a checkpoint: what it saves and where it came from.
pub(crate) struct Run<'a, C> {
    pub kind: &'static str,
    pub config: &'a C,
    pub origin: &'a Origin,
    pub training: &'a Training,
    pub params: &'a Params,
    pub normalizers: &'a Normalizers,
}

impl<C: Serialize> Run<'_, C> {
    /// Saves weights, EMA (`ema.<name>`), optimiser moments, normalisers and config to `dir`.
    pub fn save(&self, dir: &Path) -> Result<()> {
        let mut tensors = self.training.tensors(self.params)?;
        tensors.extend(self.normalizers.named_tensors(self.params.device())?);
        let config = toml::Table::try_from(self.config).expect("configs serialise");
        Ok(checkpoint::save(
            dir,
            self.kind,
            self.training.steps(),
            config,
            Some(self.origin),
            &tensors,
        )?)
    }
}

/// The checkpoint of `kind` in `dir` and its training config.
pub(crate) fn read_checkpoint<C: DeserializeOwned>(
    dir: &Path,
    kind: &str,
    device: &Device,
) -> Result<(Checkpoint, C)> {
    let saved = checkpoint::load(dir, kind, device)?;
    let config = saved
        .config
        .clone()
        .try_into()
        .map_err(|e| BaselineError::Config(format!("{}: config: {e}", dir.display())))?;
    Ok((saved, config))
}

/// `dir`'s error for a checkpoint that does not fit its model.
pub(crate) fn mismatch(dir: &Path) -> impl Fn(String) -> BaselineError + '_ {
    move |problem| BaselineError::Config(format!("{}: {problem}", dir.display()))
}

/// Writes an inference export of the training checkpoint `from` (of `kind`) into `to`: the
/// config, the EMA weights and the normalisers (no raw weights, no optimiser moments).
pub(crate) fn export(from: &Path, to: &Path, kind: &str) -> Result<()> {
    let keep = |name: &str| {
        name.starts_with("ema.")
            || Normalizers::NAMES
                .iter()
                .any(|n| name.starts_with(&format!("{n}.")))
    };
    Ok(checkpoint::export(from, to, kind, keep)?)
}

/// Checks a training's trajectories: at least one, all in `dataset`.
pub(crate) fn check_ids(dataset: &Dataset, ids: &[usize]) -> Result<()> {
    if ids.is_empty() || ids.iter().any(|&i| i >= dataset.len()) {
        return Err(BaselineError::Config(format!(
            "{} training trajectories named, of a dataset of {}: name at least one of it",
            ids.len(),
            dataset.len()
        )));
    }
    Ok(())
}
