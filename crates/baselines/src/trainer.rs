//! Training either baseline: a [`Learned`] model's loss on batches drawn from the stream
//! (seed, step), one AdamW step, an EMA of the weights, checkpoints from which a run resumes
//! exactly, and the inference export.

use std::fmt::Debug;
use std::path::Path;

use candle_core::{Device, Tensor};
use rand_chacha::ChaCha8Rng;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use subdiff_dataset::Dataset;
use subdiff_diffusion::check_batch_and_ema;
use subdiff_nn::checkpoint::{self, Origin};
use subdiff_nn::{AdamWConfig, NnError, Params, Trainer, Training, step_stream};

use crate::error::{BaselineError, Result};
use crate::shared::Normalizers;

/// A baseline's model config.
pub trait ModelConfig: Clone + PartialEq + Debug + Default + Serialize + DeserializeOwned {
    /// Checks the fields.
    fn validate(&self) -> Result<()>;
    /// The training defaults for this model (its optimiser, batch and steps).
    fn training() -> BaselineTrainConfig<Self>;
}

/// A baseline model, as its trainer needs it.
pub trait Learned: Sized {
    /// Its config.
    type Config: ModelConfig;
    /// Its checkpoint kind (its method's name).
    const KIND: &'static str;
    /// A model of `config` reading and writing through `normalizers`, its parameters drawn
    /// from `params`.
    fn build(config: &Self::Config, normalizers: Normalizers, params: Params) -> Result<Self>;
    /// Its config.
    fn config(&self) -> &Self::Config;
    /// Every trainable parameter.
    fn params(&self) -> &Params;
    /// Its normalisers.
    fn normalizers(&self) -> &Normalizers;
    /// Replaces its normalisers (a resumed run's).
    fn set_normalizers(&mut self, normalizers: Normalizers);
    /// Checks that `dataset`'s trajectories can hold its training samples.
    fn check_dataset(config: &Self::Config, dataset: &Dataset) -> Result<()>;
    /// The loss of a batch of `size` samples from the trajectories `ids`, drawn from `rng`.
    fn loss(
        &self,
        dataset: &Dataset,
        ids: &[usize],
        size: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Tensor>;
    /// A line on what it is.
    fn describe(&self) -> String;
}

/// Training parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, bound = "M: ModelConfig")]
pub struct BaselineTrainConfig<M> {
    /// The model.
    pub model: M,
    /// The optimiser.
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

impl<M: ModelConfig> Default for BaselineTrainConfig<M> {
    fn default() -> Self {
        M::training()
    }
}

impl<M: ModelConfig> BaselineTrainConfig<M> {
    /// Checks the fields (the model's too).
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        self.optimizer.validate()?;
        check_batch_and_ema(self.batch_size, self.ema_decay).map_err(BaselineError::Config)
    }
}

/// A baseline being trained.
pub struct BaselineTrainer<'a, M: Learned> {
    config: BaselineTrainConfig<M::Config>,
    model: M,
    training: Training,
    dataset: &'a Dataset,
    origin: Origin,
    ids: Vec<usize>,
}

impl<'a, M: Learned> BaselineTrainer<'a, M> {
    /// A fresh model, its normalisers fit on the trajectories `ids` of `dataset`.
    pub fn new(
        config: &BaselineTrainConfig<M::Config>,
        dataset: &'a Dataset,
        ids: Vec<usize>,
        device: &Device,
    ) -> Result<Self> {
        Self::with_params(config, dataset, ids, Params::new(config.seed, device))
    }

    fn with_params(
        config: &BaselineTrainConfig<M::Config>,
        dataset: &'a Dataset,
        ids: Vec<usize>,
        params: Params,
    ) -> Result<Self> {
        config.validate()?;
        if ids.is_empty() || ids.iter().any(|&i| i >= dataset.len()) {
            return Err(BaselineError::Config(format!(
                "{} training trajectories named, of a dataset of {}: name at least one of it",
                ids.len(),
                dataset.len()
            )));
        }
        M::check_dataset(&config.model, dataset)?;
        let normalizers = Normalizers::fit(dataset, &ids);
        let model = M::build(&config.model, normalizers, params)?;
        let training = Training::new(config.optimizer.clone(), model.params())?;
        Ok(Self {
            config: config.clone(),
            model,
            training,
            dataset,
            origin: Origin::new(&dataset.meta().task, dataset.meta().model.as_deref()),
            ids,
        })
    }

    /// The model being trained (its current weights).
    pub fn model(&self) -> &M {
        &self.model
    }

    /// A copy of the model with the EMA weights (the one to use).
    pub fn ema_model(&self) -> Result<M> {
        let device = self.model.params().device().clone();
        let model = M::build(
            &self.config.model,
            self.model.normalizers().clone(),
            Params::new(self.config.seed, &device),
        )?;
        model.params().load(self.training.ema().averages(), "")?;
        Ok(model)
    }
}

impl<'a, M: Learned> Trainer for BaselineTrainer<'a, M> {
    type Data = (&'a Dataset, Vec<usize>);
    type Config = BaselineTrainConfig<M::Config>;
    type Error = BaselineError;

    fn start(config: &Self::Config, (dataset, ids): Self::Data, device: &Device) -> Result<Self> {
        Self::new(config, dataset, ids, device)
    }

    fn resume(dir: &Path, (dataset, ids): Self::Data, device: &Device) -> Result<Self> {
        let (saved, config) = read_checkpoint::<M>(dir, device)?;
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

    fn config(&self) -> &Self::Config {
        &self.config
    }

    fn budget(config: &Self::Config) -> u64 {
        config.steps as u64
    }

    fn with_budget(config: &Self::Config, steps: u64) -> Self::Config {
        BaselineTrainConfig {
            steps: steps as usize,
            ..config.clone()
        }
    }

    fn steps(&self) -> u64 {
        self.training.steps()
    }

    fn step(&mut self) -> Result<f32> {
        let mut rng = step_stream(self.config.seed, self.training.steps() + 1);
        let loss = self
            .model
            .loss(self.dataset, &self.ids, self.config.batch_size, &mut rng)?;
        self.training
            .step(self.model.params(), &loss, self.config.ema_decay)?;
        Ok(loss.to_scalar::<f32>()?)
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let params = self.model.params();
        let mut tensors = self.training.tensors(params)?;
        tensors.extend(self.model.normalizers().named_tensors(params.device())?);
        let config = toml::Table::try_from(&self.config).expect("configs serialise");
        Ok(checkpoint::save(
            dir,
            M::KIND,
            self.steps(),
            config,
            Some(&self.origin),
            &tensors,
        )?)
    }
}

/// The model saved in the checkpoint folder `dir` (a training checkpoint or its inference
/// export), with its EMA weights.
pub fn load<M: Learned>(dir: &Path, device: &Device) -> Result<M> {
    let (saved, config) = read_checkpoint::<M>(dir, device)?;
    let mismatch = mismatch(dir);
    let normalizers = Normalizers::from_named(&saved.tensors).map_err(&mismatch)?;
    // No more parameters than the checkpoint holds: a corrupt width fails here, unallocated.
    let params = Params::new(config.seed, device).with_limit(saved.scalars());
    let model = M::build(&config.model, normalizers, params)
        .map_err(|e| BaselineError::Config(format!("{}: {e}", dir.display())))?;
    model
        .params()
        .load(&saved.tensors, "ema.")
        .map_err(&mismatch)?;
    Ok(model)
}

/// Writes an inference export of the training checkpoint `from` into `to`: the config, the
/// EMA weights and the normalisers (no raw weights, no optimiser moments). [`load`] reads it;
/// training cannot resume from it.
pub fn export<M: Learned>(from: &Path, to: &Path) -> Result<()> {
    let keep = |name: &str| {
        name.starts_with("ema.")
            || Normalizers::NAMES
                .iter()
                .any(|n| name.starts_with(&format!("{n}.")))
    };
    checkpoint::export(from, to, M::KIND, keep)?;
    // Refuse to leave an export that does not load.
    load::<M>(to, &Device::Cpu).map(|_| ())
}

/// The checkpoint of `M` in `dir` and its training config.
fn read_checkpoint<M: Learned>(
    dir: &Path,
    device: &Device,
) -> Result<(checkpoint::Checkpoint, BaselineTrainConfig<M::Config>)> {
    let saved = checkpoint::load(dir, M::KIND, device)?;
    let config = saved.config_as().map_err(mismatch(dir))?;
    Ok((saved, config))
}

/// `dir`'s error for a checkpoint that does not fit its model.
fn mismatch(dir: &Path) -> impl Fn(NnError) -> BaselineError + '_ {
    move |problem| BaselineError::Config(format!("{}: {problem}", dir.display()))
}
