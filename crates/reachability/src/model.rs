//! `ReachabilityModel`: p_ψ(k | o_a, o_b) over the travel-time bins, and the soft-minimum
//! distance d̂(o_a, o_b) = −α log Σₖ p_ψ(k | o_a, o_b) e^{−k/α} (the paper's Adaptive Subgoal
//! Resolution section), in control steps.
//!
//! The input is the normalised pair and their difference, `[o_a, o_b, o_b − o_a]` (3D values
//! for states of D = K × 3 coordinates); hidden layers are Linear + Mish; the output is one
//! logit per bin.

use std::path::Path;

use candle_core::{D, Device, Tensor};
use subdiff_nn::checkpoint::{self, Checkpoint};
use subdiff_nn::{Mlp, Normalizer, Params};

use crate::config::ReachabilityConfig;
use crate::error::{ReachabilityError, Result};

/// The checkpoint kind of a saved reachability model.
pub const KIND: &str = "reachability";

/// The travel-time classifier.
pub struct ReachabilityModel {
    config: ReachabilityConfig,
    params: Params,
    mlp: Mlp,
    normalizer: Normalizer,
}

impl ReachabilityModel {
    /// A freshly initialised model (from `config.seed`) for states normalised by `normalizer`.
    pub fn new(
        config: &ReachabilityConfig,
        normalizer: Normalizer,
        device: &Device,
    ) -> Result<Self> {
        Self::with_params(config, normalizer, Params::new(config.seed, device))
    }

    /// A model drawing its parameters from `params`.
    fn with_params(
        config: &ReachabilityConfig,
        normalizer: Normalizer,
        mut params: Params,
    ) -> Result<Self> {
        config.validate()?;
        let hidden = vec![config.hidden; config.layers];
        let inputs = 3 * normalizer.dim();
        let mlp = Mlp::new(&mut params, "", inputs, &hidden, "logits", config.bins)?;
        Ok(Self {
            config: config.clone(),
            params,
            mlp,
            normalizer,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ReachabilityConfig {
        &self.config
    }

    /// The trainable parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The state normaliser.
    pub fn normalizer(&self) -> &Normalizer {
        &self.normalizer
    }

    /// The same model with the soft minimum at temperature `temperature` (α, steps): to
    /// choose α by validation without retraining.
    pub fn with_temperature(&self, temperature: f64) -> Self {
        let mut config = self.config.clone();
        config.temperature = temperature;
        Self {
            config,
            params: self.params.clone(),
            mlp: self.mlp.clone(),
            normalizer: self.normalizer.clone(),
        }
    }

    /// The model saved in the checkpoint folder `dir` (by a [`ReachabilityTrainer`](crate::ReachabilityTrainer)'s save), for inference.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        Self::from_checkpoint(&checkpoint::load(dir, KIND, device)?, dir, device)
    }

    /// The model of a loaded checkpoint; `dir` names it in errors.
    pub(crate) fn from_checkpoint(saved: &Checkpoint, dir: &Path, device: &Device) -> Result<Self> {
        let mismatch = |p: &dyn std::fmt::Display| {
            ReachabilityError::Mismatch(format!("{}: {p}", dir.display()))
        };
        let config = ReachabilityConfig::from_saved(&saved.config)
            .map_err(|e| mismatch(&format!("config: {e}")))?;
        config.validate().map_err(|p| mismatch(&p))?;
        let normalizer = Normalizer::from_named(&saved.tensors).map_err(|e| mismatch(&e))?;
        // No more parameters than the checkpoint holds: a corrupt width fails here, unallocated.
        let params = Params::new(config.seed, device).with_limit(saved.scalars());
        let model = Self::with_params(&config, normalizer, params).map_err(|e| mismatch(&e))?;
        model
            .params
            .load(&saved.tensors, "")
            .map_err(|e| mismatch(&e))?;
        Ok(model)
    }

    /// D, the state size.
    pub fn state_dim(&self) -> usize {
        self.normalizer.dim()
    }

    /// Logits `[N, bins]` for the pairs `a`, `b` (`[N, D]` each, metres).
    pub fn logits(&self, a: &Tensor, b: &Tensor) -> Result<Tensor> {
        let (na, nb) = (self.normalizer.normalize(a)?, self.normalizer.normalize(b)?);
        let difference = (&nb - &na)?;
        let x = Tensor::cat(&[&na, &nb, &difference], 1)?;
        Ok(self.mlp.forward(&x)?)
    }

    /// d̂ for each pair, in steps. `a` and `b` hold N states of D values each (metres).
    pub fn distance(&self, a: &[f32], b: &[f32]) -> Result<Vec<f32>> {
        let dim = self.state_dim();
        if a.len() != b.len() || !a.len().is_multiple_of(dim) {
            return Err(ReachabilityError::Mismatch(format!(
                "pairs of {} and {} values for states of {dim}",
                a.len(),
                b.len()
            )));
        }
        let n = a.len() / dim;
        let device = self.params.device();
        let a = Tensor::from_slice(a, (n, dim), device)?;
        let b = Tensor::from_slice(b, (n, dim), device)?;
        let log_p = candle_nn::ops::log_softmax(&self.logits(&a, &b)?, D::Minus1)?;
        Ok(soft_min(&log_p, self.config.temperature)?.to_vec1::<f32>()?)
    }

    /// Whether each pair is reachable within the MPC horizon: d̂ < `horizon`.
    pub fn reachable(&self, a: &[f32], b: &[f32], horizon: f64) -> Result<Vec<bool>> {
        Ok(self
            .distance(a, b)?
            .into_iter()
            .map(|d| f64::from(d) < horizon)
            .collect())
    }
}

/// −α log Σₖ exp(log p(k) − k/α) over the last axis of `log_p` (`[N, bins]`), bin j meaning
/// j + 1 steps: a log-sum-exp, stable for any α.
pub fn soft_min(log_p: &Tensor, temperature: f64) -> Result<Tensor> {
    let bins = log_p.dim(D::Minus1)?;
    let steps: Vec<f32> = (1..=bins)
        .map(|k| -(k as f64 / temperature) as f32)
        .collect();
    let shifted = log_p.broadcast_add(&Tensor::new(steps.as_slice(), log_p.device())?)?;
    let max = shifted.max_keepdim(D::Minus1)?;
    let lse = (shifted
        .broadcast_sub(&max)?
        .exp()?
        .sum_keepdim(D::Minus1)?
        .log()?
        + &max)?;
    Ok((lse.squeeze(D::Minus1)? * -temperature)?)
}
