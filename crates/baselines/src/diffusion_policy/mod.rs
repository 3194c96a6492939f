//! Diffusion Policy (Chi et al., 2023), goal-conditioned: a DDPM over a chunk of the next
//! `chunk_length` gripper actions, the temporal U-Net FiLM-conditioned on the last
//! `observations` observations (keypoints and gripper) and the goal keypoints; DDIM at
//! inference, the first `execute` actions executed before the next chunk. No held positions: every action of the
//! chunk is generated ([`Held::Nothing`]).

mod hindsight;
mod train;

use std::path::Path;

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};
use subdiff_diffusion::{
    Conditioned, Held, NoiseSchedule, Prediction, Sampler, ScheduleConfig, TemporalUnet,
    UnetConfig, sample,
};
use subdiff_nn::Params;

use crate::error::{BaselineError, Result};
use crate::shared::{Normalizers, UnetWidths};

pub use hindsight::{HindsightBatch, hindsight_batch};
pub use train::{KIND, PolicyTrainConfig, PolicyTrainer};

/// The policy's shape and sampling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolicyConfig {
    /// Actions predicted per chunk (Chi et al.: 16). Called `horizon` in configs and
    /// checkpoints before 2026-12-25, a name still read.
    #[serde(alias = "horizon")]
    pub chunk_length: usize,
    /// Of them, executed before the next chunk (8).
    pub execute: usize,
    /// Observations conditioned on, the latest ones (2).
    pub observations: usize,
    /// The network's widths (its inputs follow from the rest: 3-D actions, the observations'
    /// and the goal's features as its global conditioning, nothing per position).
    pub unet: UnetWidths,
    /// The noise schedule (100 steps).
    pub schedule: ScheduleConfig,
    /// What the network predicts (ε, Chi et al.'s choice).
    pub prediction: Prediction,
    /// x̂₀ clamped to ±this at every reverse step (normalised units).
    pub clip_denoised: f64,
    /// DDIM steps at inference.
    pub ddim_steps: usize,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            chunk_length: 16,
            execute: 8,
            observations: 2,
            unet: UnetWidths::default(),
            schedule: ScheduleConfig::default(),
            prediction: Prediction::Epsilon,
            clip_denoised: 1.0,
            ddim_steps: 10,
        }
    }
}

impl PolicyConfig {
    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        let fail = |m: String| Err(BaselineError::Config(m));
        if self.chunk_length == 0 || !(1..=self.chunk_length).contains(&self.execute) {
            return fail(format!(
                "chunk_length must be positive and execute in 1..=chunk_length, got {} and {}",
                self.chunk_length, self.execute
            ));
        }
        if self.observations == 0 || self.ddim_steps == 0 {
            return fail("observations and ddim_steps must be positive".into());
        }
        if self.clip_denoised.is_nan() || self.clip_denoised <= 0.0 {
            return fail(format!(
                "clip_denoised must be positive, got {}",
                self.clip_denoised
            ));
        }
        // The widths, whatever the keypoints.
        self.network(30).validate()?;
        Ok(())
    }

    /// The conditioning features for `d` keypoint coordinates: the observations' (d + 3
    /// each) and the goal's d.
    pub fn global_dim(&self, d: usize) -> usize {
        self.observations * (d + 3) + d
    }

    /// The network for `d` keypoint coordinates.
    pub fn network(&self, d: usize) -> UnetConfig {
        UnetConfig {
            state_dim: 3,
            local_dim: 0,
            global_dim: self.global_dim(d),
            dim: self.unet.dim,
            dim_mults: self.unet.dim_mults.clone(),
            kernel: self.unet.kernel,
            groups: self.unet.groups,
        }
    }
}

/// The trained policy.
pub struct DiffusionPolicy {
    config: PolicyConfig,
    unet: TemporalUnet,
    normalizers: Normalizers,
    schedule: NoiseSchedule,
}

impl DiffusionPolicy {
    /// A policy of `config` with `normalizers`, its network's parameters drawn from `params`.
    pub fn new(config: &PolicyConfig, normalizers: Normalizers, params: Params) -> Result<Self> {
        config.validate()?;
        normalizers.check()?;
        let d = normalizers.keypoints.dim();
        Ok(Self {
            unet: TemporalUnet::new(&config.network(d), params)?,
            schedule: NoiseSchedule::cosine(&config.schedule),
            config: config.clone(),
            normalizers,
        })
    }

    /// The config.
    pub fn config(&self) -> &PolicyConfig {
        &self.config
    }

    /// The network.
    pub fn unet(&self) -> &TemporalUnet {
        &self.unet
    }

    /// The normalisers.
    pub fn normalizers(&self) -> &Normalizers {
        &self.normalizers
    }

    /// The noise schedule.
    pub fn schedule(&self) -> &NoiseSchedule {
        &self.schedule
    }

    /// The conditioning `[B, G]` of observation histories — keypoints `[B, n, D]` and gripper
    /// positions `[B, n, 3]`, oldest first — and goal keypoints `[B, D]`, all in metres.
    pub fn conditioning(
        &self,
        keypoints: &Tensor,
        gripper: &Tensor,
        goal: &Tensor,
    ) -> Result<Tensor> {
        let b = goal.dim(0)?;
        let observed = Tensor::cat(
            &[
                &self.normalizers.keypoints.normalize(keypoints)?,
                &self.normalizers.gripper.normalize(gripper)?,
            ],
            2,
        )?
        .reshape((b, ()))?;
        let goal = self.normalizers.keypoints.normalize(goal)?;
        Ok(Tensor::cat(&[&observed, &goal], 1)?)
    }

    /// Samples a chunk of `chunk_length` actions (metres) from `history` — the latest
    /// `observations` observations, oldest first, each the keypoints (D values) then the
    /// gripper (3) — towards the goal keypoints `goal`, from the noise of `seed`.
    pub fn act(&self, history: &[Vec<f32>], goal: &[f32], seed: u64) -> Result<Vec<[f32; 3]>> {
        let (n, d) = (self.config.observations, self.normalizers.keypoints.dim());
        if history.len() != n || history.iter().any(|o| o.len() != d + 3) || goal.len() != d {
            return Err(BaselineError::Shape(format!(
                "the policy reads {n} observations of {} values and a goal of {d}, got {} \
                 observations and a goal of {}",
                d + 3,
                history.len(),
                goal.len()
            )));
        }
        let device = self.unet.params().device().clone();
        let keypoints: Vec<f32> = history.iter().flat_map(|o| o[..d].to_vec()).collect();
        let gripper: Vec<f32> = history.iter().flat_map(|o| o[d..].to_vec()).collect();
        let global = self.conditioning(
            &Tensor::from_vec(keypoints, (1, n, d), &device)?,
            &Tensor::from_vec(gripper, (1, n, 3), &device)?,
            &Tensor::from_vec(goal.to_vec(), (1, d), &device)?,
        )?;
        let net = Conditioned {
            unet: &self.unet,
            global: &global,
            local: None,
        };
        let shape = Tensor::zeros(
            (1, 3, self.config.chunk_length),
            candle_core::DType::F32,
            &device,
        )?;
        let chunk = sample(
            &net,
            &self.schedule,
            &shape,
            Held::Nothing,
            Sampler::Ddim(self.config.ddim_steps),
            self.config.prediction,
            self.config.clip_denoised,
            seed,
            &mut |_, _| {},
        )?;
        let actions = self
            .normalizers
            .action
            .denormalize(&chunk.transpose(1, 2)?.contiguous()?)?
            .squeeze(0)?
            .to_vec2::<f32>()?;
        Ok(actions.into_iter().map(|a| [a[0], a[1], a[2]]).collect())
    }

    /// The policy saved in the checkpoint folder `dir` (a training checkpoint or its inference
    /// export), with its EMA weights.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        crate::trainer::load(dir, device)
    }

    pub(crate) fn set_normalizers(&mut self, normalizers: Normalizers) {
        self.normalizers = normalizers;
    }
}
