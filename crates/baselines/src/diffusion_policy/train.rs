//! Training the policy: hindsight batches, the denoising loss over every action of the chunk,
//! AdamW, an EMA of the weights, and checkpoints from which a run resumes exactly (step s
//! draws its batch from the stream (seed, s)).

use std::path::Path;

use candle_core::Device;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use subdiff_dataset::Dataset;
use subdiff_diffusion::{Conditioned, Held, LossWeighting, check_batch_and_ema, denoising_loss};
use subdiff_nn::checkpoint::Origin;
use subdiff_nn::{AdamWConfig, Params, Training};

use super::hindsight::hindsight_batch;
use super::{DiffusionPolicy, PolicyConfig};
use crate::error::{BaselineError, Result};
use crate::shared::{self, Normalizers, Run, check_ids, mismatch, read_checkpoint};

/// The checkpoint kind.
pub const KIND: &str = "diffusion-policy";

/// Training parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolicyTrainConfig {
    /// The policy.
    pub model: PolicyConfig,
    /// The optimiser (Chi et al.: AdamW, 1e-4, weight decay 1e-6).
    pub optimizer: AdamWConfig,
    /// Samples per step.
    pub batch_size: usize,
    /// Training steps.
    pub steps: usize,
    /// The EMA's decay per step.
    pub ema_decay: f64,
    /// Seed of the initialisation and of the batches.
    pub seed: u64,
}

impl Default for PolicyTrainConfig {
    fn default() -> Self {
        Self {
            model: PolicyConfig::default(),
            optimizer: AdamWConfig {
                learning_rate: 1e-4,
                weight_decay: 1e-6,
                ..AdamWConfig::default()
            },
            batch_size: 64,
            steps: 30_000,
            ema_decay: 0.995,
            seed: 0,
        }
    }
}

impl PolicyTrainConfig {
    /// Checks the fields (the model's too).
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        self.optimizer.validate()?;
        check_batch_and_ema(self.batch_size, self.ema_decay).map_err(BaselineError::Config)
    }
}

/// A policy being trained.
pub struct PolicyTrainer<'a> {
    config: PolicyTrainConfig,
    policy: DiffusionPolicy,
    training: Training,
    dataset: &'a Dataset,
    origin: Origin,
    ids: Vec<usize>,
}

impl<'a> PolicyTrainer<'a> {
    /// A fresh policy, its normalisers fit on the trajectories `ids` of `dataset`.
    pub fn new(
        config: &PolicyTrainConfig,
        dataset: &'a Dataset,
        ids: Vec<usize>,
        device: &Device,
    ) -> Result<Self> {
        Self::with_params(config, dataset, ids, Params::new(config.seed, device))
    }

    fn with_params(
        config: &PolicyTrainConfig,
        dataset: &'a Dataset,
        ids: Vec<usize>,
        params: Params,
    ) -> Result<Self> {
        let config = config.clone();
        config.validate()?;
        check_ids(dataset, &ids)?;
        if dataset.horizon() < config.model.horizon {
            return Err(BaselineError::Config(format!(
                "trajectories of {} steps cannot hold chunks of {} actions",
                dataset.horizon(),
                config.model.horizon
            )));
        }
        let normalizers = Normalizers::fit(dataset, &ids);
        let policy = DiffusionPolicy::new(&config.model, normalizers, params)?;
        let training = Training::new(config.optimizer.clone(), policy.unet().params())?;
        Ok(Self {
            config,
            policy,
            training,
            dataset,
            origin: Origin::new(&dataset.meta().task, dataset.meta().model.as_deref()),
            ids,
        })
    }

    /// One step; returns the batch's denoising loss.
    pub fn step(&mut self) -> Result<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.config.seed);
        rng.set_stream(self.training.steps() + 1);
        let model = &self.config.model;
        let device = self.policy.unet().params().device().clone();
        let batch = hindsight_batch(
            self.dataset,
            &self.ids,
            self.config.batch_size,
            model.horizon,
            model.observations,
            &mut rng,
            &device,
        )?;
        let global = self
            .policy
            .conditioning(&batch.keypoints, &batch.gripper, &batch.goal)?;
        let actions = self
            .policy
            .normalizers()
            .action
            .normalize(&batch.actions)?
            .transpose(1, 2)?
            .contiguous()?;
        let k_max = self.policy.schedule().steps();
        let k: Vec<usize> = (0..self.config.batch_size)
            .map(|_| rng.random_range(1..=k_max))
            .collect();
        let net = Conditioned {
            unet: self.policy.unet(),
            global: &global,
            local: None,
        };
        let loss = denoising_loss(
            &net,
            self.policy.schedule(),
            &actions,
            Held::Nothing,
            &k,
            model.prediction,
            LossWeighting::Uniform,
            &mut rng,
        )?;
        self.training
            .step(self.policy.unet().params(), &loss, self.config.ema_decay)?;
        Ok(loss.to_scalar::<f32>()?)
    }

    /// The training config.
    pub fn config(&self) -> &PolicyTrainConfig {
        &self.config
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.training.steps()
    }

    /// The policy being trained (its current weights).
    pub fn policy(&self) -> &DiffusionPolicy {
        &self.policy
    }

    /// A copy of the policy with the EMA weights (the one to act with).
    pub fn ema_policy(&self) -> Result<DiffusionPolicy> {
        let device = self.policy.unet().params().device().clone();
        let policy = DiffusionPolicy::new(
            &self.config.model,
            self.policy.normalizers().clone(),
            Params::new(self.config.seed, &device),
        )?;
        policy
            .unet()
            .params()
            .load(self.training.ema().averages(), "")
            .map_err(BaselineError::Config)?;
        Ok(policy)
    }

    /// Saves weights, EMA (`ema.<name>`), optimiser moments, normalisers and config to `dir`.
    pub fn save(&self, dir: &Path) -> Result<()> {
        Run {
            kind: KIND,
            config: &self.config,
            origin: &self.origin,
            training: &self.training,
            params: self.policy.unet().params(),
            normalizers: self.policy.normalizers(),
        }
        .save(dir)
    }

    /// Resumes the run saved in `dir` on the trajectories `ids` of `dataset`.
    pub fn resume(
        dir: &Path,
        dataset: &'a Dataset,
        ids: Vec<usize>,
        device: &Device,
    ) -> Result<Self> {
        let (saved, config): (_, PolicyTrainConfig) = read_checkpoint(dir, KIND, device)?;
        let mismatch = mismatch(dir);
        let params = Params::new(config.seed, device).with_limit(saved.scalars());
        let mut trainer = Self::with_params(&config, dataset, ids, params)?;
        saved.ensure_origin(dir, &trainer.origin)?;
        trainer
            .training
            .restore(trainer.policy.unet().params(), saved.step, &saved.tensors)
            .map_err(&mismatch)?;
        let normalizers = Normalizers::from_named(&saved.tensors).map_err(&mismatch)?;
        trainer.policy.set_normalizers(normalizers);
        Ok(trainer)
    }
}

/// Writes an inference export of the training checkpoint `from` into `to`: the config, the
/// EMA weights and the normalisers (no raw weights, no optimiser moments).
/// [`DiffusionPolicy::load`] reads it; training cannot resume from it.
pub fn export(from: &Path, to: &Path) -> Result<()> {
    shared::export(from, to, KIND)?;
    // Refuse to leave an export that does not load.
    DiffusionPolicy::load(to, &Device::Cpu).map(|_| ())
}
