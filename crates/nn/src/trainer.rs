//! [`Trainer`]: what every model of the project has in common while it trains: a step budget,
//! one seeded step at a time, a checkpoint folder it saves to and resumes from exactly.

use std::path::{Path, PathBuf};

use candle_core::Device;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::NnError;
use crate::{KernelLevel, checkpoint};

/// The stream training step `step` (counted from 1) of a run of `seed` draws its batch from:
/// (seed, step), so that a resumed run continues bit for bit.
pub fn step_stream(seed: u64, step: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(step);
    rng
}

/// A model trained step by step, saved into a checkpoint folder and resumed from it to the
/// same bits as a run never stopped (step s draws from the stream of (seed, s)).
///
/// Implemented by the reachability model's, the subgoal diffuser's and the baselines'
/// trainers; one driver (the experiment layer's) trains, checkpoints and resumes them all.
pub trait Trainer: Sized {
    /// What it trains on: the dataset and, where the trainer does not split it itself, the
    /// trajectories it may use.
    type Data;
    /// Its training config. A run resumes only with the config it started with, its step
    /// budget aside.
    type Config: PartialEq + Clone;
    /// Its crate's error.
    type Error: From<NnError>;

    /// A fresh run of `config` on `data`.
    fn start(config: &Self::Config, data: Self::Data, device: &Device)
    -> Result<Self, Self::Error>;

    /// The run saved in `dir` by [`save`](Self::save), on `data`.
    fn resume(dir: &Path, data: Self::Data, device: &Device) -> Result<Self, Self::Error>;

    /// The config it runs with.
    fn config(&self) -> &Self::Config;

    /// The steps a run of `config` takes.
    fn budget(config: &Self::Config) -> u64;

    /// `config` with a budget of `steps`.
    fn with_budget(config: &Self::Config, steps: u64) -> Self::Config;

    /// Steps taken so far.
    fn steps(&self) -> u64;

    /// One optimisation step; returns the batch's loss.
    fn step(&mut self) -> Result<f32, Self::Error>;

    /// Saves the run (weights, optimiser state, normalisers, config) into the folder `dir`,
    /// whole or not at all.
    fn save(&self, dir: &Path) -> Result<(), Self::Error>;

    /// The run in `dir` resumed if the folder holds one (its config must be `config`, the
    /// budget aside, and its kernel level this process's), else a fresh run of `config`; and
    /// whether it resumed.
    fn open(
        dir: &Path,
        config: &Self::Config,
        data: Self::Data,
        device: &Device,
    ) -> Result<(Self, bool), Self::Error> {
        if !dir.join("checkpoint.toml").exists() {
            return Ok((Self::start(config, data, device)?, false));
        }
        let here = KernelLevel::detect();
        if let Some(level) = checkpoint::trained_at(dir)?.filter(|level| *level != here) {
            return Err(NnError::Checkpoint {
                path: PathBuf::from(dir),
                problem: format!(
                    "holds a run trained at {} and this build runs {} here: resumed, it \
                     would not continue to the bits of a run never stopped; resume it on a \
                     build and CPU of its level, or train into another folder",
                    level.name(),
                    here.name()
                ),
            }
            .into());
        }
        let run = Self::resume(dir, data, device)?;
        let saved = Self::with_budget(run.config(), Self::budget(config));
        if saved != *config {
            return Err(NnError::Checkpoint {
                path: PathBuf::from(dir),
                problem: "holds a run with another config (only `steps` may change): remove it \
                          or train into another folder"
                    .into(),
            }
            .into());
        }
        Ok((run, true))
    }
}
