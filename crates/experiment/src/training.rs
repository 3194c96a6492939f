//! One training driver for every model of the project (any [`Trainer`]): a run resumed from its
//! folder or started there, trained to its budget one seeded step at a time, the losses kept
//! in `losses.csv` and the run checkpointed every so many steps and at the end. A run stopped at
//! any instant and started again ends with the same checkpoint and the same `losses.csv` as one
//! never stopped.
//!
//! Also the training config file (`assets/configs/default.toml` and the files read over it)
//! and the models' configs as a dataset and a task decide them.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use candle_core::Device;
use serde::Deserialize;
use subdiff_baselines::{DecisionTrainConfig, PolicyTrainConfig};
use subdiff_dataset::Dataset;
use subdiff_diffusion::{
    CloudSpec, GlobalScene, LocalScene, TrainConfig as DiffusionTrainConfig, VolumeSpec,
};
use subdiff_nn::Trainer;
use subdiff_planner::{Now, OldField};
use subdiff_reachability::ReachabilityConfig;
use subdiff_tasks::Task;

/// The training config file.
#[derive(Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Steps between checkpoints.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: usize,
    /// The reachability model.
    #[serde(default)]
    pub reachability: ReachabilityConfig,
    /// The subgoal diffuser (its state and global sizes follow the dataset).
    #[serde(default)]
    pub diffusion: DiffusionTrainConfig,
    /// The Diffusion Policy baseline (its conditioning size follows the dataset).
    #[serde(default)]
    pub policy: PolicyTrainConfig,
    /// The Decision Diffuser baseline (its state size follows the dataset).
    #[serde(default)]
    pub decision: DecisionTrainConfig,
}

fn default_checkpoint_every() -> usize {
    500
}

/// The training config's fields changed on 2026-12-25: the baselines' `horizon`, read under
/// its new names (their checkpoints read it by a serde alias), and the reachability model's
/// copy of H, refused (its checkpoints drop it: [`ReachabilityConfig::from_saved`]).
const OLD_FIELDS: [OldField; 3] = [
    OldField {
        table: &["policy", "model"],
        name: "horizon",
        now: Now::Named("chunk_length"),
    },
    OldField {
        table: &["decision", "model"],
        name: "horizon",
        now: Now::Named("plan_length"),
    },
    OldField {
        table: &["reachability"],
        name: ReachabilityConfig::RETIRED,
        now: Now::Gone(
            "H, the threshold of d̂ < H, is the planner config's `mppi.horizon` (delete the line)",
        ),
    },
];

/// The default training config, `assets/configs/default.toml`: every config file is read over
/// it.
pub fn default_config() -> PathBuf {
    subdiff_tasks::assets_dir()
        .join("configs")
        .join("default.toml")
}

/// The training config at `path`, field by field over the default one (a field the file does
/// not set is default.toml's; an empty file is exactly default.toml, not the library's
/// defaults), every value checked.
pub fn read_config(path: &Path) -> Result<TrainConfig> {
    let layers = [default_config(), path.to_path_buf()];
    let config: TrainConfig = subdiff_planner::read_layers_with_old(&layers, &OLD_FIELDS)
        .context("invalid training config")?;
    anyhow::ensure!(
        config.checkpoint_every >= 1,
        "{}: checkpoint_every must be at least 1",
        path.display()
    );
    config
        .reachability
        .validate()
        .with_context(|| path.display().to_string())?;
    Ok(config)
}

/// Which scene encoders the diffuser has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scene {
    /// None: the plain diffuser.
    None,
    /// The global feature alone.
    Global,
    /// The local feature alone.
    Local,
    /// Both.
    Both,
}

/// The diffuser's training config of `config` on `dataset`: its state size the dataset's, its
/// encoders `scene`'s if given (an added one with `task`'s grid, its workspace, and point
/// cloud, its surface; one the config sets keeps its settings), its global size following.
pub fn diffusion_config(
    config: &DiffusionTrainConfig,
    dataset: &Dataset,
    task: &dyn Task,
    scene: Option<Scene>,
) -> Result<DiffusionTrainConfig> {
    let mut diffusion = config.clone();
    let d = dataset.num_keypoints() * 3;
    diffusion.model.unet.state_dim = d;
    if let Some(choice) = scene {
        let (global, local) = match choice {
            Scene::None => (false, false),
            Scene::Global => (true, false),
            Scene::Local => (false, true),
            Scene::Both => (true, true),
        };
        let encoders = &mut diffusion.model.scene;
        let workspace = task.workspace();
        let surface = task.surface();
        encoders.global = global.then(|| {
            encoders.global.take().unwrap_or_else(|| GlobalScene {
                volume: VolumeSpec::over(workspace.min, workspace.max),
                cnn: Default::default(),
            })
        });
        encoders.local = local.then(|| {
            encoders.local.take().unwrap_or_else(|| {
                LocalScene::over(CloudSpec {
                    segments: surface.segments,
                    quads: surface.quads,
                    ..CloudSpec::default()
                })
            })
        });
    }
    diffusion.model.unet.global_dim = 2 * d + diffusion.model.scene.feature();
    diffusion.validate()?;
    Ok(diffusion)
}

/// The run of `config` on `data` in `dir`: resumed if the folder holds one (of the same config,
/// its budget aside), else started. Returns it and whether it resumed.
pub fn open<T: Trainer>(dir: &Path, config: &T::Config, data: T::Data) -> Result<(T, bool)>
where
    T::Error: std::error::Error + Send + Sync + 'static,
{
    Ok(T::open(dir, config, data, &Device::Cpu)?)
}

/// What a training run tells as it goes (the command line draws a bar and a loss curve).
pub trait Progress {
    /// `name` trains from step `from` to `total`.
    fn start(&mut self, name: &str, from: u64, total: u64);
    /// A step is done: the steps so far and the batch's loss.
    fn step(&mut self, steps: u64, loss: f32);
    /// The run was checkpointed in `dir` (or resumed from its checkpoint) with the losses so
    /// far, in step order.
    fn checkpoint(&mut self, dir: &Path, losses: &[(u64, f32)]) -> Result<()>;
}

/// What a call of [`train`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trained {
    /// Steps trained by this call (none if the run was done).
    pub steps: u64,
    /// Seconds it took.
    pub seconds: f64,
}

/// Trains `trainer` (saved in `dir`) to `total` steps (the budget of the config it was opened
/// with, [`Trainer::budget`]; a resumed run may have had a smaller one): each step's loss appended to
/// `<dir>/losses.csv`, the run checkpointed every `checkpoint_every` steps and at the end
/// (the losses first, so that a stop between the two leaves losses the checkpoint's step
/// cuts back), `progress` told of each checkpoint, and of the one resumed from. A loss that
/// is not finite stops it with an error naming `name` and the step.
pub fn train<T: Trainer>(
    name: &str,
    trainer: &mut T,
    dir: &Path,
    total: u64,
    checkpoint_every: usize,
    progress: &mut dyn Progress,
) -> Result<Trained>
where
    T::Error: std::error::Error + Send + Sync + 'static,
{
    anyhow::ensure!(checkpoint_every >= 1, "checkpoint_every must be at least 1");
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let losses_path = dir.join("losses.csv");
    let mut losses = match std::fs::read_to_string(&losses_path) {
        Ok(csv) => parse_losses(&csv),
        Err(err) if err.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(err) => return Err(err).with_context(|| format!("reading {}", losses_path.display())),
    };
    // Losses past the checkpoint were written by a run stopped before it checkpointed.
    let start = trainer.steps();
    losses.retain(|&(step, _)| step <= start);
    progress.start(name, start, total);
    if start > 0 {
        // A stop between a checkpoint and its report (the loss curve) left the report behind.
        progress.checkpoint(dir, &losses)?;
    }
    let began = Instant::now();
    while trainer.steps() < total {
        let loss = trainer
            .step()
            .with_context(|| format!("{name}: step {}", trainer.steps() + 1))?;
        let steps = trainer.steps();
        anyhow::ensure!(
            loss.is_finite(),
            "{name}: the loss became {loss} at step {steps}"
        );
        losses.push((steps, loss));
        progress.step(steps, loss);
        if steps.is_multiple_of(checkpoint_every as u64) || steps == total {
            subdiff_files::write(&losses_path, losses_csv(&losses).as_bytes())
                .with_context(|| format!("writing {}", losses_path.display()))?;
            trainer
                .save(dir)
                .with_context(|| format!("{name}: saving {}", dir.display()))?;
            progress.checkpoint(dir, &losses)?;
        }
    }
    Ok(Trained {
        steps: trainer.steps() - start,
        seconds: began.elapsed().as_secs_f64(),
    })
}

/// Reads `step,loss` rows (after a header) from `csv`.
pub fn parse_losses(csv: &str) -> Vec<(u64, f32)> {
    csv.lines()
        .skip(1)
        .filter_map(|line| {
            let (step, loss) = line.split_once(',')?;
            Some((step.parse().ok()?, loss.parse().ok()?))
        })
        .collect()
}

/// `step,loss` rows under a header: what [`parse_losses`] reads.
pub fn losses_csv(losses: &[(u64, f32)]) -> String {
    let mut csv = String::from("step,loss\n");
    for (step, loss) in losses {
        csv += &format!("{step},{loss}\n");
    }
    csv
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_config_file_overrides_default_toml_field_by_field() {
        let dir = tempfile::tempdir().unwrap();
        let empty = dir.path().join("empty.toml");
        std::fs::write(&empty, "").unwrap();
        let default = read_config(&default_config()).unwrap();
        assert_eq!(read_config(&empty).unwrap(), default);
        // Not the library's defaults, which differ (and stay what older checkpoints mean).
        let library: TrainConfig = toml::from_str("").unwrap();
        assert_ne!(library.diffusion.steps, default.diffusion.steps);

        // quick.toml: what it sets, and default.toml's values where it is silent.
        let quick_path = default_config().with_file_name("quick.toml");
        let quick = read_config(&quick_path).unwrap();
        assert_eq!((quick.diffusion.steps, quick.diffusion.batch_size), (30, 8));
        assert_eq!(quick.diffusion.model.hierarchy, [2, 3, 5]);
        assert_eq!(
            quick.diffusion.optimizer.learning_rate,
            default.diffusion.optimizer.learning_rate
        );
        assert_eq!(
            quick.diffusion.model.prediction,
            default.diffusion.model.prediction
        );
        assert_eq!(quick.reachability.bins, default.reachability.bins);
        assert_eq!((quick.policy.steps, quick.policy.model.unet.dim), (30, 16));
        assert_eq!(quick.policy.model.chunk_length, 16);
        assert_eq!(default.policy.optimizer.learning_rate, 1e-4);

        // One field deep in a table, with the rest of that table kept.
        let one = dir.path().join("one.toml");
        std::fs::write(&one, "[diffusion.model.unet]\ndim = 64\n").unwrap();
        let one = read_config(&one).unwrap();
        assert_eq!(one.diffusion.model.unet.dim, 64);
        assert_eq!(
            one.diffusion.model.unet.kernel,
            default.diffusion.model.unet.kernel
        );
        assert_eq!(one.diffusion.steps, default.diffusion.steps);

        // Unknown keys are still refused by name, with the user's file named.
        let typo = dir.path().join("typo.toml");
        std::fs::write(&typo, "[diffusion]\nbatchsize = 3\n").unwrap();
        let err = format!("{:#}", read_config(&typo).unwrap_err());
        assert!(
            err.contains("typo.toml") && err.contains("batchsize"),
            "{err}"
        );
    }

    #[test]
    fn configs_under_the_old_names_read_or_say_what_to_change() {
        let dir = tempfile::tempdir().unwrap();
        let default = read_config(&default_config()).unwrap();
        // The baselines' `horizon` reads as `chunk_length` and `plan_length`.
        let old = dir.path().join("old.toml");
        std::fs::write(
            &old,
            "[policy.model]\nhorizon = 12\nexecute = 6\n[decision.model]\nhorizon = 40\n",
        )
        .unwrap();
        let old = read_config(&old).unwrap();
        assert_eq!(
            (old.policy.model.chunk_length, old.policy.model.execute),
            (12, 6)
        );
        assert_eq!(old.decision.model.plan_length, 40);
        assert_eq!(old.decision.model.replan, default.decision.model.replan);
        // The reachability model's copy of H is refused, naming the file and where H is.
        let copy = dir.path().join("copy.toml");
        std::fs::write(&copy, "[reachability]\nhorizon = 10.0\n").unwrap();
        let err = format!("{:#}", read_config(&copy).unwrap_err());
        assert!(
            err.contains("copy.toml") && err.contains("reachability.horizon"),
            "{err}"
        );
        assert!(err.contains("mppi.horizon"), "{err}");
    }
}
