//! Training the policy: hindsight batches and the denoising loss over every action of the
//! chunk (Chi et al.: AdamW at 1e-4, weight decay 1e-6).

use candle_core::Tensor;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use subdiff_dataset::Dataset;
use subdiff_diffusion::{Conditioned, Held, LossWeighting, denoising_loss};
use subdiff_nn::{AdamWConfig, Params};

use super::hindsight::hindsight_batch;
use super::{DiffusionPolicy, PolicyConfig};
use crate::error::{BaselineError, Result};
use crate::shared::Normalizers;
use crate::trainer::{BaselineTrainConfig, BaselineTrainer, Learned, ModelConfig};

/// The checkpoint kind.
pub const KIND: &str = "diffusion-policy";

/// The policy's training parameters.
pub type PolicyTrainConfig = BaselineTrainConfig<PolicyConfig>;

/// A policy being trained.
pub type PolicyTrainer<'a> = BaselineTrainer<'a, DiffusionPolicy>;

impl ModelConfig for PolicyConfig {
    fn validate(&self) -> Result<()> {
        PolicyConfig::validate(self)
    }

    fn training() -> BaselineTrainConfig<Self> {
        BaselineTrainConfig {
            model: Self::default(),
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

impl Learned for DiffusionPolicy {
    type Config = PolicyConfig;
    const KIND: &'static str = KIND;

    fn build(config: &PolicyConfig, normalizers: Normalizers, params: Params) -> Result<Self> {
        Self::new(config, normalizers, params)
    }

    fn config(&self) -> &PolicyConfig {
        DiffusionPolicy::config(self)
    }

    fn params(&self) -> &Params {
        self.unet().params()
    }

    fn normalizers(&self) -> &Normalizers {
        DiffusionPolicy::normalizers(self)
    }

    fn set_normalizers(&mut self, normalizers: Normalizers) {
        DiffusionPolicy::set_normalizers(self, normalizers);
    }

    fn check_dataset(config: &PolicyConfig, dataset: &Dataset) -> Result<()> {
        if dataset.steps() < config.chunk_length {
            return Err(BaselineError::Config(format!(
                "trajectories of {} steps cannot hold chunks of {} actions",
                dataset.steps(),
                config.chunk_length
            )));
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
        let config = DiffusionPolicy::config(self);
        let device = self.unet().params().device().clone();
        let batch = hindsight_batch(
            dataset,
            ids,
            size,
            config.chunk_length,
            config.observations,
            rng,
            &device,
        )?;
        let global = self.conditioning(&batch.keypoints, &batch.gripper, &batch.goal)?;
        let actions = DiffusionPolicy::normalizers(self)
            .action
            .normalize(&batch.actions)?
            .transpose(1, 2)?
            .contiguous()?;
        let k_max = self.schedule().steps();
        let k: Vec<usize> = (0..size).map(|_| rng.random_range(1..=k_max)).collect();
        let net = Conditioned {
            unet: self.unet(),
            global: &global,
            local: None,
        };
        Ok(denoising_loss(
            &net,
            self.schedule(),
            &actions,
            Held::Nothing,
            &k,
            config.prediction,
            LossWeighting::Uniform,
            rng,
        )?)
    }

    fn describe(&self) -> String {
        let config = DiffusionPolicy::config(self);
        format!(
            "diffusion policy: {} parameters, chunks of {} actions ({} executed) after {} observations",
            self.unet().params().count(),
            config.chunk_length,
            config.execute,
            config.observations,
        )
    }
}
