//! Training the Decision Diffuser: per step, the denoising loss over a batch of windows (their
//! ends held) plus the inverse dynamics' squared error on a batch of transitions (normalised
//! actions), one AdamW step on both networks (Ajay et al.: Adam at 2e-4).

use candle_core::Tensor;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use subdiff_dataset::Dataset;
use subdiff_diffusion::{Conditioned, Held, LossWeighting, denoising_loss};
use subdiff_nn::{AdamWConfig, Params};

use super::batch::window_batch;
use super::{DecisionConfig, DecisionDiffuser};
use crate::error::{BaselineError, Result};
use crate::shared::Normalizers;
use crate::trainer::{BaselineTrainConfig, BaselineTrainer, Learned, ModelConfig};

/// The checkpoint kind.
pub const KIND: &str = "decision-diffuser";

/// The Decision Diffuser's training parameters.
pub type DecisionTrainConfig = BaselineTrainConfig<DecisionConfig>;

/// A Decision Diffuser being trained.
pub type DecisionTrainer<'a> = BaselineTrainer<'a, DecisionDiffuser>;

impl ModelConfig for DecisionConfig {
    fn validate(&self) -> Result<()> {
        DecisionConfig::validate(self)
    }

    fn training() -> BaselineTrainConfig<Self> {
        BaselineTrainConfig {
            model: Self::default(),
            optimizer: AdamWConfig {
                learning_rate: 2e-4,
                weight_decay: 0.0,
                ..AdamWConfig::default()
            },
            batch_size: 32,
            steps: 20_000,
            ema_decay: 0.995,
            seed: 0,
        }
    }
}

impl Learned for DecisionDiffuser {
    type Config = DecisionConfig;
    const KIND: &'static str = KIND;

    fn build(config: &DecisionConfig, normalizers: Normalizers, params: Params) -> Result<Self> {
        Self::new(config, normalizers, params)
    }

    fn config(&self) -> &DecisionConfig {
        DecisionDiffuser::config(self)
    }

    fn params(&self) -> &Params {
        DecisionDiffuser::params(self)
    }

    fn normalizers(&self) -> &Normalizers {
        DecisionDiffuser::normalizers(self)
    }

    fn set_normalizers(&mut self, normalizers: Normalizers) {
        DecisionDiffuser::set_normalizers(self, normalizers);
    }

    fn check_dataset(_config: &DecisionConfig, dataset: &Dataset) -> Result<()> {
        if dataset.steps() == 0 {
            return Err(BaselineError::Config(
                "trajectories of one state hold no transition".into(),
            ));
        }
        Ok(())
    }

    fn loss(
        &self,
        dataset: &Dataset,
        ids: &[usize],
        size: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Tensor> {
        let config = DecisionDiffuser::config(self);
        let device = self.params().device().clone();
        let h = config.plan_length;
        let batch = window_batch(dataset, ids, size, h, rng, &device)?;
        let first = batch.states.narrow(1, 0, 1)?.squeeze(1)?;
        let last = batch.states.narrow(1, h - 1, 1)?.squeeze(1)?;
        let global = self.conditioning(&first, &last)?;
        let normalizers = DecisionDiffuser::normalizers(self);
        let x0 = normalizers
            .keypoints
            .normalize(&batch.states)?
            .transpose(1, 2)?
            .contiguous()?;
        let k_max = self.schedule().steps();
        let k: Vec<usize> = (0..size).map(|_| rng.random_range(1..=k_max)).collect();
        let net = Conditioned {
            unet: self.unet(),
            global: &global,
            local: None,
        };
        let denoising = denoising_loss(
            &net,
            self.schedule(),
            &x0,
            Held::Ends,
            &k,
            config.prediction,
            LossWeighting::Uniform,
            rng,
        )?;
        let actions = normalizers.action.normalize(&batch.actions)?;
        let predicted = self.inverse(&batch.from, &batch.to, &batch.gripper)?;
        let inverse = (predicted - actions)?.sqr()?.mean_all()?;
        Ok((denoising + inverse)?)
    }

    fn describe(&self) -> String {
        let config = DecisionDiffuser::config(self);
        format!(
            "decision diffuser: {} parameters, plans of {} states replanned every {} steps",
            self.params().count(),
            config.plan_length,
            config.replan,
        )
    }
}
