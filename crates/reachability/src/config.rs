//! `ReachabilityConfig`: the classifier, its training and its evaluation.

use serde::{Deserialize, Serialize};
use subdiff_nn::AdamWConfig;

use crate::error::ReachabilityError;

/// Parameters of the reachability model; the paper's where it gives them (40 bins).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachabilityConfig {
    /// Travel-time bins: bin j (0-based) means j + 1 steps, the last one that many or more
    /// (paper: 40).
    pub bins: usize,
    /// Width of the hidden layers.
    pub hidden: usize,
    /// Hidden layers (Linear + Mish), at least 1.
    pub layers: usize,
    /// α, the soft-minimum's temperature, in steps: d̂ = −α log Σₖ p(k) e^{−k/α}. Lower
    /// approaches the smallest likely travel time; higher, the mean. Default 8, chosen by
    /// validation on the rope dataset (`docs/results.md`; `subdiff train` prints the sweep).
    pub temperature: f64,
    /// Training pairs are at most this many steps apart (the rest of a trajectory beyond is
    /// rarely informative); pairs of `bins` steps or more train the last bin.
    pub max_gap: usize,
    /// Fraction of pairs whose second state comes from another trajectory, labelled with the
    /// last bin (a deviation from the paper; 0 turns it off).
    pub negative_fraction: f64,
    /// Pairs per training step.
    pub batch_size: usize,
    /// Training steps.
    pub steps: usize,
    /// The optimiser.
    pub optimizer: AdamWConfig,
    /// Every `holdout_every`-th trajectory (by index) is held out for evaluation.
    pub holdout_every: usize,
    /// Seed of the initialisation and of the training pairs.
    pub seed: u64,
}

impl Default for ReachabilityConfig {
    fn default() -> Self {
        Self {
            bins: 40,
            hidden: 256,
            layers: 3,
            temperature: 8.0,
            max_gap: 60,
            negative_fraction: 0.0,
            batch_size: 256,
            steps: 4000,
            optimizer: AdamWConfig::default(),
            holdout_every: 10,
            seed: 0,
        }
    }
}

impl ReachabilityConfig {
    /// The field that configs and checkpoints saved before 2026-12-25 hold and this config no
    /// longer has: `horizon`, a copy of H, the threshold of d̂ < H, which comes from the planner
    /// config alone (`mppi.horizon`). The model never read it.
    pub const RETIRED: &str = "horizon";

    /// The config saved in a checkpoint: its fields, the [retired](Self::RETIRED) one dropped.
    pub fn from_saved(saved: &toml::Table) -> Result<Self, toml::de::Error> {
        let mut table = saved.clone();
        table.remove(Self::RETIRED);
        table.try_into()
    }

    /// The largest sizes accepted (bins, hidden width, layers, pairs per step): far past any
    /// model this runs, short of an allocation that would end the process.
    pub const MAX_SIZES: (usize, usize, usize, usize) = (10_000, 16_384, 64, 1 << 20);

    /// Checks the fields.
    pub fn validate(&self) -> Result<(), ReachabilityError> {
        let (bins, hidden, layers, batch) = Self::MAX_SIZES;
        if self.bins > bins
            || self.hidden > hidden
            || self.layers > layers
            || self.batch_size > batch
        {
            return Err(ReachabilityError::Config(format!(
                "bins, hidden, layers and batch_size must be at most {bins}, {hidden}, {layers} \
                 and {batch}, got {}, {}, {} and {}",
                self.bins, self.hidden, self.layers, self.batch_size
            )));
        }
        if self.bins < 2
            || self.hidden == 0
            || self.layers == 0
            || self.batch_size == 0
            || self.max_gap == 0
        {
            return Err(ReachabilityError::Config(
                "bins (>= 2), hidden, layers, batch_size and max_gap must be positive".into(),
            ));
        }
        if !(self.temperature.is_finite() && self.temperature > 0.0) {
            return Err(ReachabilityError::Config(format!(
                "temperature must be positive, got {}",
                self.temperature
            )));
        }
        if !(0.0..=1.0).contains(&self.negative_fraction) {
            return Err(ReachabilityError::Config(format!(
                "negative_fraction must be in [0, 1], got {}",
                self.negative_fraction
            )));
        }
        if self.holdout_every < 2 {
            return Err(ReachabilityError::Config(
                "holdout_every must be at least 2".into(),
            ));
        }
        self.optimizer
            .validate()
            .map_err(|e| ReachabilityError::Config(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checkpoints_retired_copy_of_h_is_dropped_and_nothing_else_is() {
        let mut saved = toml::Table::try_from(ReachabilityConfig::default()).unwrap();
        assert!(!saved.contains_key(ReachabilityConfig::RETIRED));
        saved.insert(ReachabilityConfig::RETIRED.into(), toml::Value::Float(10.0));
        assert_eq!(
            ReachabilityConfig::from_saved(&saved).unwrap(),
            ReachabilityConfig::default()
        );
        // Any other unknown field is still refused by name.
        saved.insert("hiden".into(), toml::Value::Integer(3));
        let err = ReachabilityConfig::from_saved(&saved)
            .unwrap_err()
            .to_string();
        assert!(err.contains("hiden"), "{err}");
    }
}
