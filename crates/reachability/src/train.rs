//! Training the classifier with cross-entropy, checkpoints and exact resumption.
//!
//! Step s draws its pairs from the stream (seed, s), so a run resumed from a checkpoint of
//! step s draws what the uninterrupted run would have: same seed, same weights.

use std::path::Path;

use candle_core::{Device, Tensor};
use subdiff_dataset::Dataset;
use subdiff_nn::checkpoint::{self, Origin};
use subdiff_nn::{AdamW, Normalizer, Trainer, step_stream};

use crate::config::ReachabilityConfig;
use crate::error::{ReachabilityError, Result};
use crate::model::{KIND, ReachabilityModel};
use crate::pairs::{split, training_pairs};

/// A model being trained on a dataset.
pub struct ReachabilityTrainer<'a> {
    model: ReachabilityModel,
    optimizer: AdamW,
    dataset: &'a Dataset,
    /// What the checkpoints record they were trained for: the dataset's task and model.
    origin: Origin,
    train_ids: Vec<usize>,
}

impl<'a> ReachabilityTrainer<'a> {
    /// A fresh model with its normaliser fit on the training trajectories of `dataset`.
    pub fn new(config: &ReachabilityConfig, dataset: &'a Dataset, device: &Device) -> Result<Self> {
        config.validate()?;
        if dataset.len() < 2 || dataset.steps() < 2 {
            return Err(ReachabilityError::Mismatch(format!(
                "the dataset has {} trajectories of {} steps: training needs at least 2 of at \
                 least 2 steps (one trajectory is held out for evaluation)",
                dataset.len(),
                dataset.steps()
            )));
        }
        // With holdout_every ≥ 2 (validated), at least one trajectory is left to train on.
        let train_ids = split(dataset, config.holdout_every, false);
        let dim = dataset.num_keypoints() * 3;
        let states = train_ids
            .iter()
            .flat_map(|&i| (0..=dataset.steps()).map(move |t| dataset.state(i, t)));
        let normalizer = Normalizer::fit(states, dim, 1e-3);
        let model = ReachabilityModel::new(config, normalizer, device)?;
        let optimizer = AdamW::new(config.optimizer.clone(), model.params())?;
        Ok(Self {
            model,
            optimizer,
            dataset,
            origin: Origin::new(&dataset.meta().task, dataset.meta().model.as_deref()),
            train_ids,
        })
    }

    /// The model.
    pub fn model(&self) -> &ReachabilityModel {
        &self.model
    }
}

impl<'a> Trainer for ReachabilityTrainer<'a> {
    type Data = &'a Dataset;
    type Config = ReachabilityConfig;
    type Error = ReachabilityError;

    fn start(config: &ReachabilityConfig, dataset: &'a Dataset, device: &Device) -> Result<Self> {
        Self::new(config, dataset, device)
    }

    fn resume(dir: &Path, dataset: &'a Dataset, device: &Device) -> Result<Self> {
        let saved = checkpoint::load(dir, KIND, device)?;
        let model = ReachabilityModel::from_checkpoint(&saved, dir, device)?;
        let mut trainer = Self::new(model.config(), dataset, device)?;
        saved.ensure_origin(dir, &trainer.origin)?;
        trainer.model = model;
        trainer
            .optimizer
            .restore(saved.step, &saved.tensors)
            .map_err(|p| ReachabilityError::Mismatch(format!("{}: {p}", dir.display())))?;
        Ok(trainer)
    }

    fn config(&self) -> &ReachabilityConfig {
        self.model.config()
    }

    fn budget(config: &ReachabilityConfig) -> u64 {
        config.steps as u64
    }

    fn with_budget(config: &ReachabilityConfig, steps: u64) -> ReachabilityConfig {
        ReachabilityConfig {
            steps: steps as usize,
            ..config.clone()
        }
    }

    fn step(&mut self) -> Result<f32> {
        let config = self.model.config().clone();
        let mut rng = step_stream(config.seed, self.optimizer.steps() + 1);
        let batch = training_pairs(
            self.dataset,
            &self.train_ids,
            config.batch_size,
            config.bins,
            config.max_gap,
            config.negative_fraction,
            &mut rng,
        );
        let device = self.model.params().device().clone();
        let dim = self.model.state_dim();
        let n = batch.labels.len();
        let a = Tensor::from_vec(batch.a, (n, dim), &device)?;
        let b = Tensor::from_vec(batch.b, (n, dim), &device)?;
        let labels = Tensor::from_vec(batch.labels, n, &device)?;
        let loss = candle_nn::loss::cross_entropy(&self.model.logits(&a, &b)?, &labels)?;
        self.optimizer
            .step(self.model.params(), &loss.backward()?)?;
        Ok(loss.to_scalar::<f32>()?)
    }

    fn steps(&self) -> u64 {
        self.optimizer.steps()
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let mut tensors: Vec<(String, Tensor)> = self
            .model
            .params()
            .vars()
            .map(|(n, v)| (n.to_string(), v.as_tensor().clone()))
            .collect();
        tensors.extend(self.optimizer.state()?);
        tensors.extend(
            self.model
                .normalizer()
                .named_tensors(self.model.params().device())?,
        );
        let config = toml::Table::try_from(self.model.config()).expect("configs serialise");
        let step = self.steps();
        Ok(checkpoint::save(
            dir,
            KIND,
            step,
            config,
            Some(&self.origin),
            &tensors,
        )?)
    }
}

/// Writes an inference export of the training checkpoint `from` into `to`: the weights, the
/// normaliser and the config, no optimiser moments ([`ReachabilityModel::load`] reads it;
/// training cannot resume from it).
pub fn export(from: &Path, to: &Path) -> Result<()> {
    let model = ReachabilityModel::load(from, &Device::Cpu)?;
    let weights: Vec<String> = model.params().vars().map(|(n, _)| n.to_string()).collect();
    let keep = |name: &str| name.starts_with("normalizer.") || weights.iter().any(|w| w == name);
    checkpoint::export(from, to, KIND, keep)?;
    ReachabilityModel::load(to, &Device::Cpu).map(|_| ())
}
