//! Decision Diffuser (Ajay et al., 2023) as the paper evaluates it: a diffusion model over a
//! dense trajectory of H = 100 object states, and an inverse-dynamics network
//! (o_t, o_{t+1}, gripper_t) → u_t that turns the planned states into actions; the trajectory
//! is replanned every `replan` steps.
//!
//! The current state is held at the trajectory's start and the goal at its end
//! ([`Held::Ends`], the subgoal diffuser's inpainting), and both are also its global
//! conditioning. Ajay et al. condition on returns through classifier-free guidance; for a
//! goal, holding it where the trajectory must end says the same with nothing to tune (a
//! guidance weight would need its own search, which a 60-minute budget cannot afford), and it
//! is how Diffuser (Janner et al., 2022) conditions its goal-reaching plans.

mod batch;
mod train;

use std::path::Path;

use candle_core::{DType, Device, Tensor};
use serde::{Deserialize, Serialize};
use subdiff_diffusion::{
    Conditioned, Held, NoiseSchedule, Prediction, Sampler, ScheduleConfig, TemporalUnet,
    UnetConfig, sample,
};
use subdiff_nn::{Mlp, Params};

use crate::error::{BaselineError, Result};
use crate::shared::{Normalizers, UnetWidths};

pub use batch::{WindowBatch, window_batch};
pub use train::{DecisionTrainConfig, DecisionTrainer, KIND};

/// The model's shape, sampling and replanning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecisionConfig {
    /// States of a planned trajectory, the current one first and the goal last (100).
    /// Called `horizon` in configs and checkpoints before 2026-12-25, a name still read.
    #[serde(alias = "horizon")]
    pub plan_length: usize,
    /// Control steps executed along a plan before the next one (10).
    pub replan: usize,
    /// The trajectory network's widths (its inputs: D per position, o_cur and o_G as its
    /// global conditioning).
    pub unet: UnetWidths,
    /// The inverse-dynamics network.
    pub inverse: InverseConfig,
    /// The noise schedule (100 steps).
    pub schedule: ScheduleConfig,
    /// What the network predicts: x₀, the subgoal diffuser's choice for chains of states
    /// (docs/results.md: ε failed there at this budget).
    pub prediction: Prediction,
    /// x̂₀ clamped to ±this at every reverse step (normalised units).
    pub clip_denoised: f64,
    /// DDIM steps at inference.
    pub ddim_steps: usize,
}

impl Default for DecisionConfig {
    fn default() -> Self {
        Self {
            plan_length: 100,
            replan: 10,
            unet: UnetWidths::default(),
            inverse: InverseConfig::default(),
            schedule: ScheduleConfig::default(),
            prediction: Prediction::Sample,
            clip_denoised: 1.0,
            ddim_steps: 10,
        }
    }
}

/// The inverse-dynamics MLP (Linear + Mish).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InverseConfig {
    /// Width of its hidden layers (256).
    pub hidden: usize,
    /// Hidden layers (2).
    pub layers: usize,
}

impl Default for InverseConfig {
    fn default() -> Self {
        Self {
            hidden: 256,
            layers: 2,
        }
    }
}

impl DecisionConfig {
    /// The widest inverse-dynamics layer and the most layers accepted.
    const MAX_INVERSE: (usize, usize) = (1 << 14, 16);

    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        let fail = |m: String| Err(BaselineError::Config(m));
        if self.plan_length < 3 || !(1..self.plan_length).contains(&self.replan) {
            return fail(format!(
                "plan_length must be at least 3 (the ends are given) and replan in 1..plan_length, \
                 got {} and {}",
                self.plan_length, self.replan
            ));
        }
        let (hidden, layers) = Self::MAX_INVERSE;
        if !(1..=hidden).contains(&self.inverse.hidden) || self.inverse.layers > layers {
            return fail(format!(
                "inverse: hidden must be in 1..={hidden} and layers at most {layers}, got {} \
                 and {}",
                self.inverse.hidden, self.inverse.layers
            ));
        }
        if self.ddim_steps == 0 || self.clip_denoised.is_nan() || self.clip_denoised <= 0.0 {
            return fail(format!(
                "ddim_steps and clip_denoised must be positive, got {} and {}",
                self.ddim_steps, self.clip_denoised
            ));
        }
        // The widths, whatever the keypoints.
        self.network(30).validate()?;
        Ok(())
    }

    /// The trajectory network for `d` keypoint coordinates.
    pub fn network(&self, d: usize) -> UnetConfig {
        UnetConfig {
            state_dim: d,
            local_dim: 0,
            global_dim: 2 * d,
            dim: self.unet.dim,
            dim_mults: self.unet.dim_mults.clone(),
            kernel: self.unet.kernel,
            groups: self.unet.groups,
        }
    }
}

/// The trained Decision Diffuser.
pub struct DecisionDiffuser {
    config: DecisionConfig,
    unet: TemporalUnet,
    inverse: Mlp,
    normalizers: Normalizers,
    schedule: NoiseSchedule,
}

impl DecisionDiffuser {
    /// A model of `config` with `normalizers`, both networks' parameters drawn from `params`
    /// (the inverse dynamics' under `inverse.`; [`Self::params`] holds both).
    pub fn new(
        config: &DecisionConfig,
        normalizers: Normalizers,
        mut params: Params,
    ) -> Result<Self> {
        config.validate()?;
        normalizers.check()?;
        let d = normalizers.keypoints.dim();
        let hidden = vec![config.inverse.hidden; config.inverse.layers];
        let inverse = Mlp::new(&mut params, "inverse.", 2 * d + 3, &hidden, "action", 3)?;
        Ok(Self {
            unet: TemporalUnet::new(&config.network(d), params)?,
            inverse,
            schedule: NoiseSchedule::cosine(&config.schedule),
            config: config.clone(),
            normalizers,
        })
    }

    /// The config.
    pub fn config(&self) -> &DecisionConfig {
        &self.config
    }

    /// The trajectory network.
    pub fn unet(&self) -> &TemporalUnet {
        &self.unet
    }

    /// Every trainable parameter: the trajectory network's and the inverse dynamics'.
    pub fn params(&self) -> &Params {
        self.unet.params()
    }

    /// The normalisers.
    pub fn normalizers(&self) -> &Normalizers {
        &self.normalizers
    }

    /// The noise schedule.
    pub fn schedule(&self) -> &NoiseSchedule {
        &self.schedule
    }

    /// The global conditioning `[B, 2D]` of current states and goals (`[B, D]` each, metres).
    pub fn conditioning(&self, current: &Tensor, goal: &Tensor) -> Result<Tensor> {
        let k = &self.normalizers.keypoints;
        Ok(Tensor::cat(
            &[&k.normalize(current)?, &k.normalize(goal)?],
            1,
        )?)
    }

    /// The inverse dynamics' actions `[N, 3]`, normalised, for states `from` and `to` `[N, D]`
    /// and the gripper `[N, 3]` at `from` (metres).
    pub fn inverse(&self, from: &Tensor, to: &Tensor, gripper: &Tensor) -> Result<Tensor> {
        let n = &self.normalizers;
        let x = Tensor::cat(
            &[
                &n.keypoints.normalize(from)?,
                &n.keypoints.normalize(to)?,
                &n.gripper.normalize(gripper)?,
            ],
            1,
        )?;
        Ok(self.inverse.forward(&x)?)
    }

    /// Plans `plan_length` states (metres) from `current` to `goal` (D values each), the first
    /// and last of them those two, from the noise of `seed`.
    pub fn plan(&self, current: &[f32], goal: &[f32], seed: u64) -> Result<Vec<Vec<f32>>> {
        let (d, h) = (self.normalizers.keypoints.dim(), self.config.plan_length);
        if current.len() != d || goal.len() != d {
            return Err(BaselineError::Shape(format!(
                "the model plans between states of {d} values, got {} and {}",
                current.len(),
                goal.len()
            )));
        }
        let device = self.params().device().clone();
        let current = Tensor::from_vec(current.to_vec(), (1, d), &device)?;
        let goal = Tensor::from_vec(goal.to_vec(), (1, d), &device)?;
        let global = self.conditioning(&current, &goal)?;
        // The ends given, in the chain's layout [1, D, H]; the middle only gives the shape.
        let ends = global.reshape((1, 2, d))?.transpose(1, 2)?;
        let middle = Tensor::zeros((1, d, h - 2), DType::F32, &device)?;
        let known = Tensor::cat(
            &[&ends.narrow(2, 0, 1)?, &middle, &ends.narrow(2, 1, 1)?],
            2,
        )?;
        let net = Conditioned {
            unet: &self.unet,
            global: &global,
            local: None,
        };
        let chain = sample(
            &net,
            &self.schedule,
            &known,
            Held::Ends,
            Sampler::Ddim(self.config.ddim_steps),
            self.config.prediction,
            self.config.clip_denoised,
            seed,
            &mut |_, _| {},
        )?;
        let states = self
            .normalizers
            .keypoints
            .denormalize(&chain.transpose(1, 2)?.contiguous()?)?
            .squeeze(0)?;
        Ok(states.to_vec2::<f32>()?)
    }

    /// The action (metres) that takes the object from `from` to `to` (D values each) with the
    /// gripper at `gripper`.
    pub fn act(&self, from: &[f32], to: &[f32], gripper: &[f32; 3]) -> Result<[f32; 3]> {
        let d = self.normalizers.keypoints.dim();
        if from.len() != d || to.len() != d {
            return Err(BaselineError::Shape(format!(
                "the inverse dynamics reads states of {d} values, got {} and {}",
                from.len(),
                to.len()
            )));
        }
        let device = self.params().device();
        let state = |s: &[f32]| Tensor::from_vec(s.to_vec(), (1, d), device);
        let gripper = Tensor::from_vec(gripper.to_vec(), (1, 3), device)?;
        let action = self.inverse(&state(from)?, &state(to)?, &gripper)?;
        let a = self
            .normalizers
            .action
            .denormalize(&action)?
            .squeeze(0)?
            .to_vec1::<f32>()?;
        Ok([a[0], a[1], a[2]])
    }

    /// The model saved in the checkpoint folder `dir` (a training checkpoint or its inference
    /// export), with its EMA weights.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        crate::trainer::load(dir, device)
    }

    pub(crate) fn set_normalizers(&mut self, normalizers: Normalizers) {
        self.normalizers = normalizers;
    }
}
