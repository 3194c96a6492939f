//! Training the Decision Diffuser: per step, the denoising loss over a batch of windows (their
//! ends held) plus the inverse dynamics' squared error on a batch of transitions (normalised
//! actions), one AdamW step on both networks, an EMA of the weights, and checkpoints from which
//! a run resumes exactly (step s draws its batch from the stream (seed, s)).

use std::path::Path;

use candle_core::Device;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use subdiff_dataset::Dataset;
use subdiff_diffusion::{Conditioned, Held, LossWeighting, check_batch_and_ema, denoising_loss};
use subdiff_nn::checkpoint::Origin;
use subdiff_nn::{AdamWConfig, Params, Training};

use super::batch::window_batch;
use super::{DecisionConfig, DecisionDiffuser};
use crate::error::{BaselineError, Result};
use crate::shared::{self, Normalizers, Run, check_ids, mismatch, read_checkpoint};

/// The checkpoint kind.
pub const KIND: &str = "decision-diffuser";

/// Training parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecisionTrainConfig {
    /// The model.
    pub model: DecisionConfig,
    /// The optimiser (Ajay et al.: Adam at 2e-4).
    pub optimizer: AdamWConfig,
    /// Windows (and transitions) per step.
    pub batch_size: usize,
    /// Training steps.
    pub steps: usize,
    /// The EMA's decay per step.
    pub ema_decay: f64,
    /// Seed of the initialisation and of the batches.
    pub seed: u64,
}

impl Default for DecisionTrainConfig {
    fn default() -> Self {
        Self {
            model: DecisionConfig::default(),
            optimizer: AdamWConfig {
                learning_rate: 2e-4,
                weight_decay: 0.0,
                ..AdamWConfig::default()
            },
            batch_size: 32,
            steps: 10_000,
            ema_decay: 0.995,
            seed: 0,
        }
    }
}

impl DecisionTrainConfig {
    /// Checks the fields (the model's too).
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        self.optimizer.validate()?;
        check_batch_and_ema(self.batch_size, self.ema_decay).map_err(BaselineError::Config)
    }
}

/// A Decision Diffuser being trained.
pub struct DecisionTrainer<'a> {
    config: DecisionTrainConfig,
    model: DecisionDiffuser,
    training: Training,
    dataset: &'a Dataset,
    origin: Origin,
    ids: Vec<usize>,
}

impl<'a> DecisionTrainer<'a> {
    /// A fresh model, its normalisers fit on the trajectories `ids` of `dataset`.
    pub fn new(
        config: &DecisionTrainConfig,
        dataset: &'a Dataset,
        ids: Vec<usize>,
        device: &Device,
    ) -> Result<Self> {
        Self::with_params(config, dataset, ids, Params::new(config.seed, device))
    }

    fn with_params(
        config: &DecisionTrainConfig,
        dataset: &'a Dataset,
        ids: Vec<usize>,
        params: Params,
    ) -> Result<Self> {
        let config = config.clone();
        config.validate()?;
        check_ids(dataset, &ids)?;
        if dataset.horizon() + 1 < config.model.horizon {
            return Err(BaselineError::Config(format!(
                "trajectories of {} states cannot hold windows of {}",
                dataset.horizon() + 1,
                config.model.horizon
            )));
        }
        let normalizers = Normalizers::fit(dataset, &ids);
        let model = DecisionDiffuser::new(&config.model, normalizers, params)?;
        let training = Training::new(config.optimizer.clone(), model.params())?;
        Ok(Self {
            config,
            model,
            training,
            dataset,
            origin: Origin::new(&dataset.meta().task, dataset.meta().model.as_deref()),
            ids,
        })
    }

    /// One step; returns the batch's loss: the denoising loss plus the inverse dynamics'.
    pub fn step(&mut self) -> Result<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.config.seed);
        rng.set_stream(self.training.steps() + 1);
        let (model, size) = (&self.model, self.config.batch_size);
        let device = model.params().device().clone();
        let batch = window_batch(
            self.dataset,
            &self.ids,
            size,
            self.config.model.horizon,
            &mut rng,
            &device,
        )?;
        let h = self.config.model.horizon;
        let first = batch.states.narrow(1, 0, 1)?.squeeze(1)?;
        let last = batch.states.narrow(1, h - 1, 1)?.squeeze(1)?;
        let global = model.conditioning(&first, &last)?;
        let x0 = model
            .normalizers()
            .keypoints
            .normalize(&batch.states)?
            .transpose(1, 2)?
            .contiguous()?;
        let k_max = model.schedule().steps();
        let k: Vec<usize> = (0..size).map(|_| rng.random_range(1..=k_max)).collect();
        let net = Conditioned {
            unet: model.unet(),
            global: &global,
            local: None,
        };
        let denoising = denoising_loss(
            &net,
            model.schedule(),
            &x0,
            Held::Ends,
            &k,
            self.config.model.prediction,
            LossWeighting::Uniform,
            &mut rng,
        )?;
        let actions = model.normalizers().action.normalize(&batch.actions)?;
        let predicted = model.inverse(&batch.from, &batch.to, &batch.gripper)?;
        let inverse = (predicted - actions)?.sqr()?.mean_all()?;
        let loss = (denoising + inverse)?;
        self.training
            .step(model.params(), &loss, self.config.ema_decay)?;
        Ok(loss.to_scalar::<f32>()?)
    }

    /// The training config.
    pub fn config(&self) -> &DecisionTrainConfig {
        &self.config
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.training.steps()
    }

    /// The model being trained (its current weights).
    pub fn model(&self) -> &DecisionDiffuser {
        &self.model
    }

    /// A copy of the model with the EMA weights (the one to plan with).
    pub fn ema_model(&self) -> Result<DecisionDiffuser> {
        let device = self.model.params().device().clone();
        let model = DecisionDiffuser::new(
            &self.config.model,
            self.model.normalizers().clone(),
            Params::new(self.config.seed, &device),
        )?;
        model
            .params()
            .load(self.training.ema().averages(), "")
            .map_err(BaselineError::Config)?;
        Ok(model)
    }

    /// Saves weights, EMA (`ema.<name>`), optimiser moments, normalisers and config to `dir`.
    pub fn save(&self, dir: &Path) -> Result<()> {
        Run {
            kind: KIND,
            config: &self.config,
            origin: &self.origin,
            training: &self.training,
            params: self.model.params(),
            normalizers: self.model.normalizers(),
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
        let (saved, config): (_, DecisionTrainConfig) = read_checkpoint(dir, KIND, device)?;
        let mismatch = mismatch(dir);
        let params = Params::new(config.seed, device).with_limit(saved.scalars());
        let mut trainer = Self::with_params(&config, dataset, ids, params)?;
        saved.ensure_origin(dir, &trainer.origin)?;
        trainer
            .training
            .restore(trainer.model.params(), saved.step, &saved.tensors)
            .map_err(&mismatch)?;
        let normalizers = Normalizers::from_named(&saved.tensors).map_err(&mismatch)?;
        trainer.model.set_normalizers(normalizers);
        Ok(trainer)
    }
}

/// Writes an inference export of the training checkpoint `from` into `to`: the config, the
/// EMA weights and the normalisers (no raw weights, no optimiser moments).
/// [`DecisionDiffuser::load`] reads it; training cannot resume from it.
pub fn export(from: &Path, to: &Path) -> Result<()> {
    shared::export(from, to, KIND)?;
    // Refuse to leave an export that does not load.
    DecisionDiffuser::load(to, &Device::Cpu).map(|_| ())
}
