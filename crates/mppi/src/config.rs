//! `MppiConfig`: the sampler's parameters, defaulting to the paper's (Implementation section).

use serde::{Deserialize, Serialize};

use crate::error::{MppiError, Result};

/// Parameters of [`Mppi`](crate::Mppi). The defaults are the paper's, for a 3-D gripper
/// displacement control in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MppiConfig {
    /// K, sampled control sequences per iteration (paper: 80). More samples find better
    /// sequences at proportionally more rollouts.
    pub num_samples: usize,
    /// H, control steps per sequence (paper: 10).
    pub horizon: usize,
    /// Σ, the diagonal of the sampling noise covariance, one entry per control dimension
    /// (paper's "noise scale 0.001": Σ = 0.001·I, σ ≈ 3.2 cm per step). Its length is the
    /// control dimension. Raising it explores farther.
    pub noise_sigma: Vec<f64>,
    /// λ, the temperature of the weights softmax(−(c − min c)/λ) (paper: 0.02). Lower
    /// concentrates the update on the best samples.
    pub temperature: f64,
    /// Refinement iterations at the first command after a reset (paper: 5).
    pub first_iterations: usize,
    /// Refinement iterations at later commands, warm-started (paper: 2).
    pub iterations: usize,
    /// Per-dimension lower bound of a control (default −0.02 m, the dynamics' step bound).
    pub u_min: Vec<f64>,
    /// Per-dimension upper bound of a control (default 0.02 m).
    pub u_max: Vec<f64>,
    /// The control appended at the end of the nominal sequence when it shifts (default 0).
    pub u_init: Vec<f64>,
    /// Controls returned by each command (and shifted out of the nominal sequence); default 1.
    pub u_per_command: usize,
    /// Add pytorch_mppi's control-cost term λ Σₜ Uₜᵀ Σ⁻¹ εₜ to each sample's cost (U the
    /// nominal sequence, ε the sample's noise): the information-theoretic MPPI's penalty on
    /// moving the plan. Off by default, as the paper does not state it.
    pub control_cost: bool,
    /// Seed of the sampling noise; each command and iteration derives its own stream from it.
    pub seed: u64,
}

impl Default for MppiConfig {
    fn default() -> Self {
        Self {
            num_samples: 80,
            horizon: 10,
            noise_sigma: vec![0.001; 3],
            temperature: 0.02,
            first_iterations: 5,
            iterations: 2,
            u_min: vec![-0.02; 3],
            u_max: vec![0.02; 3],
            u_init: vec![0.0; 3],
            u_per_command: 1,
            control_cost: false,
            seed: 0,
        }
    }
}

impl MppiConfig {
    /// The control dimension (the length of `noise_sigma`).
    pub fn control_dim(&self) -> usize {
        self.noise_sigma.len()
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        let fail = |message: String| Err(MppiError::Config(message));
        let du = self.control_dim();
        if du == 0 {
            return fail("noise_sigma must have one entry per control dimension".into());
        }
        for (name, values) in [
            ("u_min", &self.u_min),
            ("u_max", &self.u_max),
            ("u_init", &self.u_init),
        ] {
            if values.len() != du {
                return fail(format!(
                    "{name} has {} entries, noise_sigma {du}",
                    values.len()
                ));
            }
        }
        if !self.noise_sigma.iter().all(|s| s.is_finite() && *s > 0.0) {
            return fail(format!(
                "noise_sigma entries must be positive, got {:?}",
                self.noise_sigma
            ));
        }
        if !(self.temperature.is_finite() && self.temperature > 0.0) {
            return fail(format!(
                "temperature must be positive, got {}",
                self.temperature
            ));
        }
        if self.num_samples == 0
            || self.horizon == 0
            || self.first_iterations == 0
            || self.iterations == 0
        {
            return fail(
                "num_samples, horizon, first_iterations and iterations must be at least 1".into(),
            );
        }
        if self.u_per_command == 0 || self.u_per_command > self.horizon {
            return fail(format!(
                "u_per_command must be in 1..={}, got {}",
                self.horizon, self.u_per_command
            ));
        }
        let bounds = self.u_min.iter().zip(&self.u_max).zip(&self.u_init);
        if !bounds
            .into_iter()
            .all(|((lo, hi), init)| lo <= hi && (lo..=hi).contains(&init))
        {
            return fail("each dimension needs u_min <= u_init <= u_max".into());
        }
        Ok(())
    }
}
