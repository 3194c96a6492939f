//! Training the diffuser: AdamW, an EMA of the weights (paired with them by name), and
//! checkpoints from which a run resumes exactly (step s draws its batch from the stream
//! (seed, s)); the trained model loaded from one ([`SubgoalDiffuser::load`]) or exported.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use candle_core::{Device, Tensor};
use rand::RngExt;
use serde::{Deserialize, Serialize};
use subdiff_dataset::Dataset;
use subdiff_nn::checkpoint::{self, Origin};
use subdiff_nn::{AdamWConfig, NnError, Normalizer, Params, Trainer, Training, step_stream};

use crate::data::{LevelBatch, level_batch};
use crate::error::{DiffusionError, Result};
use crate::interpolation::even_positions;
use crate::model::{DiffuserConfig, Normalization, SubgoalDiffuser};
use crate::process::{Held, LossWeighting, denoising_loss, prefix_mask};
use crate::scene::SceneVolume;

/// The checkpoint kind.
pub const KIND: &str = "subgoal-diffuser";

/// Training parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// The model.
    pub model: DiffuserConfig,
    /// The optimiser.
    pub optimizer: AdamWConfig,
    /// Chains per step.
    pub batch_size: usize,
    /// Training steps.
    pub steps: usize,
    /// The EMA's decay per step (0.995).
    pub ema_decay: f64,
    /// EMA warm-up: at step t the decay is min(`ema_decay`, (1 + t) / (10 + t)), so the
    /// average forgets its random initialisation within the first hundred steps (off: the
    /// decay is `ema_decay` from the first step).
    pub ema_warmup: bool,
    /// The learning rate over the run (constant: the optimiser's).
    pub lr_schedule: LrSchedule,
    /// How the loss weighs the noise levels.
    pub loss_weighting: LossWeighting,
    /// Seed of the initialisation and of the batches.
    pub seed: u64,
}

/// The learning rate over a run of `steps` steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LrSchedule {
    /// The optimiser's learning rate throughout.
    #[default]
    Constant,
    /// Cosine decay from the optimiser's learning rate to 0 at the last step.
    Cosine,
}

impl LrSchedule {
    /// The learning rate's factor at step `step` (0-based) of `steps`.
    pub fn factor(self, step: u64, steps: usize) -> f64 {
        match self {
            Self::Constant => 1.0,
            Self::Cosine => {
                let progress = (step as f64 / steps.max(1) as f64).min(1.0);
                0.5 * (1.0 + (std::f64::consts::PI * progress).cos())
            }
        }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            model: DiffuserConfig::default(),
            optimizer: AdamWConfig {
                learning_rate: 2e-4,
                ..AdamWConfig::default()
            },
            batch_size: 32,
            steps: 20_000,
            ema_decay: 0.995,
            ema_warmup: false,
            lr_schedule: LrSchedule::Constant,
            loss_weighting: LossWeighting::Uniform,
            seed: 0,
        }
    }
}

impl TrainConfig {
    /// Checks the fields (the model's too), so that a bad value is refused before training.
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        self.optimizer.validate()?;
        check_batch_and_ema(self.batch_size, self.ema_decay).map_err(DiffusionError::Config)
    }
}

/// Checks a trainer's batch size (1 to 65,536) and EMA decay (in [0, 1]); the problem, if
/// either is out of range.
pub fn check_batch_and_ema(batch_size: usize, ema_decay: f64) -> std::result::Result<(), String> {
    if batch_size == 0 || batch_size > 1 << 16 {
        return Err(format!(
            "batch_size must be in 1..={}, got {batch_size}",
            1 << 16
        ));
    }
    if !(0.0..=1.0).contains(&ema_decay) {
        return Err(format!("ema_decay must be in [0, 1], got {ema_decay}"));
    }
    Ok(())
}

/// A diffuser being trained.
pub struct DiffusionTrainer<'a> {
    config: TrainConfig,
    model: SubgoalDiffuser,
    training: Training,
    dataset: &'a Dataset,
    /// What the checkpoints record they were trained for: the dataset's task and model.
    origin: Origin,
    ids: Vec<usize>,
    /// The global encoder's input per trajectory, computed when first drawn (a volume is
    /// fixed; only the encoder's weights change) and kept: 4 bytes a grid node, about 60 KB a
    /// trajectory on the notebook's default grid (32 × 25 × 19).
    volumes: HashMap<usize, SceneVolume>,
}

impl<'a> DiffusionTrainer<'a> {
    /// A fresh model, its normaliser fit on the trajectories `ids` of `dataset`.
    pub fn new(
        config: &TrainConfig,
        dataset: &'a Dataset,
        ids: Vec<usize>,
        device: &Device,
    ) -> Result<Self> {
        Self::with_params(config, dataset, ids, Params::new(config.seed, device))
    }

    /// [`DiffusionTrainer::new`] drawing the model's parameters from `params`.
    fn with_params(
        config: &TrainConfig,
        dataset: &'a Dataset,
        ids: Vec<usize>,
        params: Params,
    ) -> Result<Self> {
        config.validate()?;
        let finest = config.model.hierarchy.last().copied().unwrap_or(0);
        if ids.is_empty() || ids.iter().any(|&i| i >= dataset.len()) {
            return Err(DiffusionError::Config(format!(
                "{} training trajectories named, of a dataset of {}: name at least one of it",
                ids.len(),
                dataset.len()
            )));
        }
        if dataset.steps() + 1 < finest {
            return Err(DiffusionError::Config(format!(
                "trajectories of {} steps cannot hold the finest level's {finest} states",
                dataset.steps()
            )));
        }
        let d = dataset.num_keypoints() * 3;
        if config.model.unet.state_dim != d {
            return Err(DiffusionError::Config(format!(
                "state_dim {} for a dataset of {d}",
                config.model.unet.state_dim
            )));
        }
        let states = ids
            .iter()
            .flat_map(|&i| (0..=dataset.steps()).map(move |t| dataset.state(i, t)));
        let normalizer = match config.model.normalization {
            Normalization::Standard => Normalizer::fit(states, d, 1e-3),
            Normalization::Range => Normalizer::fit_range(states, d, 1e-3),
        };
        let model = SubgoalDiffuser::new(&config.model, normalizer, params)?;
        let training = Training::new(config.optimizer.clone(), model.unet().params())?;
        Ok(Self {
            config: config.clone(),
            model,
            training,
            dataset,
            origin: Origin::new(&dataset.meta().task, dataset.meta().model.as_deref()),
            ids,
            volumes: HashMap::new(),
        })
    }

    /// The scene features of a batch (none for a model without scene encoders): each chain's
    /// trajectory's scene (the dataset's obstacle rows), with the object at the chain's first
    /// state.
    fn scene_features(&mut self, batch: &LevelBatch) -> Result<Option<Tensor>> {
        if !self.config.model.scene.is_enabled() {
            return Ok(None);
        }
        let scenes: Vec<_> = batch
            .trajectories
            .iter()
            .map(|&i| self.dataset.scene(i))
            .collect();
        for (&i, scene) in batch.trajectories.iter().zip(&scenes) {
            if !self.volumes.contains_key(&i)
                && let Some(volume) = self.model.scene_volume(scene)?
            {
                self.volumes.insert(i, volume);
            }
        }
        let volumes: Vec<&SceneVolume> = batch
            .trajectories
            .iter()
            .filter_map(|i| self.volumes.get(i))
            .collect();
        let states: Vec<&[f32]> = batch
            .trajectories
            .iter()
            .zip(&batch.starts)
            .map(|(&i, &t)| self.dataset.state(i, t))
            .collect();
        let scenes: Vec<_> = scenes.iter().collect();
        self.model.scene_features(&volumes, &scenes, &states)
    }

    /// The model being trained (its current weights).
    pub fn model(&self) -> &SubgoalDiffuser {
        &self.model
    }

    /// A copy of the model with the EMA weights (the one to sample from).
    pub fn ema_model(&self) -> Result<SubgoalDiffuser> {
        let device = self.model.unet().params().device().clone();
        let model = SubgoalDiffuser::new(
            &self.config.model,
            self.model.normalizer().clone(),
            Params::new(self.config.seed, &device),
        )?;
        model
            .unet()
            .params()
            .load(self.training.ema().averages(), "")?;
        Ok(model)
    }

    /// The EMA weights by name.
    pub fn ema(&self) -> &BTreeMap<String, Tensor> {
        self.training.ema().averages()
    }
}

impl<'a> Trainer for DiffusionTrainer<'a> {
    type Data = (&'a Dataset, Vec<usize>);
    type Config = TrainConfig;
    type Error = DiffusionError;

    fn start(config: &TrainConfig, (dataset, ids): Self::Data, device: &Device) -> Result<Self> {
        Self::new(config, dataset, ids, device)
    }

    fn resume(dir: &Path, (dataset, ids): Self::Data, device: &Device) -> Result<Self> {
        let saved = checkpoint::load(dir, KIND, device)?;
        let mismatch = |p: NnError| DiffusionError::Config(format!("{}: {p}", dir.display()));
        let config = saved_config(&saved).map_err(mismatch)?;
        // No more parameters than the checkpoint holds: a corrupt width fails here, unallocated.
        let params = Params::new(config.seed, device).with_limit(saved.scalars());
        let mut trainer = Self::with_params(&config, dataset, ids, params)?;
        saved.ensure_origin(dir, &trainer.origin)?;
        trainer
            .training
            .restore(trainer.model.unet().params(), saved.step, &saved.tensors)
            .map_err(mismatch)?;
        trainer
            .model
            .set_normalizer(Normalizer::from_named(&saved.tensors).map_err(mismatch)?);
        Ok(trainer)
    }

    fn config(&self) -> &TrainConfig {
        &self.config
    }

    fn budget(config: &TrainConfig) -> u64 {
        config.steps as u64
    }

    fn with_budget(config: &TrainConfig, steps: u64) -> TrainConfig {
        TrainConfig {
            steps: steps as usize,
            ..config.clone()
        }
    }

    fn steps(&self) -> u64 {
        self.training.steps()
    }

    fn step(&mut self) -> Result<f32> {
        let mut rng = step_stream(self.config.seed, self.training.steps() + 1);
        let batch = level_batch(
            &self.model,
            self.dataset,
            &self.ids,
            self.config.batch_size,
            &mut rng,
        )?;
        let m_prev = batch.previous.dim(2)?;
        let local = self.model.local_conditioning(
            &batch.previous,
            &even_positions(m_prev),
            batch.target.dim(2)?,
        )?;
        let scene = self.scene_features(&batch)?;
        let global = self
            .model
            .global_conditioning(&batch.target, scene.as_ref())?;
        let k_max = self.model.schedule().steps();
        let k: Vec<usize> = (0..self.config.batch_size)
            .map(|_| rng.random_range(1..=k_max))
            .collect();
        // With a history, each chain's first h states are given too, h in 1..=M − 2.
        let m = batch.target.dim(2)?;
        let mask = if self.config.model.history {
            let given: Vec<usize> = (0..self.config.batch_size)
                .map(|_| rng.random_range(1..=m - 2))
                .collect();
            Some(prefix_mask(&given, m, batch.target.device())?)
        } else {
            None
        };
        let held = mask.as_ref().map_or(Held::Ends, Held::Mask);
        let loss = denoising_loss(
            &self.model.denoiser(&global, &local),
            self.model.schedule(),
            &batch.target,
            held,
            &k,
            self.config.model.prediction,
            self.config.loss_weighting,
            &mut rng,
        )?;
        let step = self.training.steps();
        // (A constant schedule's factor is exactly 1: the rate is the optimiser's, bit for bit.)
        let factor = self.config.lr_schedule.factor(step, self.config.steps);
        self.training
            .set_learning_rate(self.config.optimizer.learning_rate * factor);
        let decay = if self.config.ema_warmup {
            self.config
                .ema_decay
                .min((1.0 + step as f64) / (10.0 + step as f64))
        } else {
            self.config.ema_decay
        };
        self.training
            .step(self.model.unet().params(), &loss, decay)?;
        Ok(loss.to_scalar::<f32>()?)
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let params = self.model.unet().params();
        let mut tensors = self.training.tensors(params)?;
        tensors.extend(self.model.normalizer().named_tensors(params.device())?);
        let config = toml::Table::try_from(&self.config).expect("configs serialise");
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

/// Writes an inference export of the training checkpoint `from` into `to`: what sampling
/// needs and nothing else (the config, the EMA weights, the normaliser; no raw weights, no
/// optimiser moments). [`SubgoalDiffuser::load`] reads it like a training checkpoint; training
/// cannot resume from it.
pub fn export(from: &Path, to: &Path) -> Result<()> {
    let keep = |name: &str| name.starts_with("ema.") || name.starts_with("normalizer.");
    checkpoint::export(from, to, KIND, keep)?;
    // Refuse to leave an export that does not load.
    SubgoalDiffuser::load(to, &Device::Cpu).map(|_| ())
}

impl SubgoalDiffuser {
    /// The model saved in the training checkpoint folder `dir` (by `DiffusionTrainer::save`),
    /// with its EMA weights: the ones to sample from.
    pub fn load(dir: &Path, device: &Device) -> Result<Self> {
        let saved = checkpoint::load(dir, KIND, device)?;
        let mismatch =
            |p: &dyn std::fmt::Display| DiffusionError::Config(format!("{}: {p}", dir.display()));
        let config = saved_config(&saved).map_err(|e| mismatch(&e))?;
        let normalizer = Normalizer::from_named(&saved.tensors).map_err(|e| mismatch(&e))?;
        // No more parameters than the checkpoint holds: a corrupt width fails here, unallocated.
        let params = Params::new(config.seed, device).with_limit(saved.scalars());
        let model = Self::new(&config.model, normalizer, params).map_err(|e| mismatch(&e))?;
        model
            .unet()
            .params()
            .load(&saved.tensors, "ema.")
            .map_err(|e| mismatch(&e))?;
        Ok(model)
    }
}

/// The training config a checkpoint holds, brought up to date: checkpoints written before the
/// scene encoders carry `model.scene_dim = 0` (a size no run could train other than 0), which
/// is dropped.
fn saved_config(saved: &checkpoint::Checkpoint) -> Result<TrainConfig, NnError> {
    let mut config = saved.config.clone();
    if let Some(toml::Value::Table(model)) = config.get_mut("model")
        && let Some(legacy) = model.remove("scene_dim")
        && legacy.as_integer() != Some(0)
    {
        return Err(NnError::SavedConfig(format!(
            "model.scene_dim = {legacy} (an external scene feature, no longer taken: the \
             model's own encoders are [model.scene])"
        )));
    }
    config
        .try_into()
        .map_err(|e: toml::de::Error| NnError::SavedConfig(e.to_string()))
}
