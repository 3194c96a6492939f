//! The DDPM noise schedule: the cosine schedule of Nichol & Dhariwal (2021).
//!
//! ᾱ(t) = f(t)/f(0) with f(t) = cos²(((t/K) + s)/(1 + s) · π/2), βₜ = min(1 − ᾱₜ/ᾱₜ₋₁, β_max),
//! then ᾱ recomputed as Π(1 − β) from the clipped β (t = 1…K; index 0 of the vectors is t = 1).

use serde::{Deserialize, Serialize};

use crate::error::DiffusionError;

/// Parameters of the schedule; the defaults are the paper's DDPM setting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScheduleConfig {
    /// K, the diffusion steps (default 100).
    pub steps: usize,
    /// s, the cosine schedule's offset (0.008).
    pub offset: f64,
    /// β's upper bound (0.999).
    pub max_beta: f64,
}

impl Default for ScheduleConfig {
    fn default() -> Self {
        Self {
            steps: 100,
            offset: 0.008,
            max_beta: 0.999,
        }
    }
}

impl ScheduleConfig {
    /// The largest K accepted: ten times DDPM's 1,000; more is a corrupt value, not a model.
    pub const MAX_STEPS: usize = 10_000;

    /// Checks the fields: 1 ≤ K ≤ [`MAX_STEPS`](Self::MAX_STEPS), a finite s ≥ 0, β_max in
    /// (0, 1).
    pub fn validate(&self) -> Result<(), DiffusionError> {
        if self.steps == 0 || self.steps > Self::MAX_STEPS {
            return Err(DiffusionError::Config(format!(
                "schedule: steps (K) must be in 1..={}, got {}",
                Self::MAX_STEPS,
                self.steps
            )));
        }
        if !(self.offset.is_finite() && self.offset >= 0.0) {
            return Err(DiffusionError::Config(format!(
                "schedule: offset must be non-negative, got {}",
                self.offset
            )));
        }
        if !(self.max_beta > 0.0 && self.max_beta < 1.0) {
            return Err(DiffusionError::Config(format!(
                "schedule: max_beta must be in (0, 1), got {}",
                self.max_beta
            )));
        }
        Ok(())
    }
}

/// βₜ, αₜ = 1 − βₜ and ᾱₜ = Πₛ≤ₜ αₛ for t = 1…K.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSchedule {
    /// βₜ.
    pub betas: Vec<f64>,
    /// ᾱₜ.
    pub alphas_cumprod: Vec<f64>,
}

impl NoiseSchedule {
    /// The cosine schedule.
    pub fn cosine(config: &ScheduleConfig) -> Self {
        let k = config.steps as f64;
        let f = |t: f64| {
            (((t / k) + config.offset) / (1.0 + config.offset) * std::f64::consts::FRAC_PI_2)
                .cos()
                .powi(2)
        };
        let betas: Vec<f64> = (1..=config.steps)
            .map(|t| (1.0 - f(t as f64) / f(t as f64 - 1.0)).min(config.max_beta))
            .collect();
        let alphas_cumprod = betas
            .iter()
            .scan(1.0, |product, beta| {
                *product *= 1.0 - beta;
                Some(*product)
            })
            .collect();
        Self {
            betas,
            alphas_cumprod,
        }
    }

    /// K.
    pub fn steps(&self) -> usize {
        self.betas.len()
    }
}
