//! `subdiff train`: trains the reachability model, then the subgoal diffuser, from a dataset
//! (with `--method straight-line`, the reachability model alone; with `diffusion-policy` or
//! `decision-diffuser`, that baseline), each with a progress bar, a loss curve (`losses.csv`,
//! `losses.png`), checkpoints and resumption; prints the reachability evaluation on held-out
//! trajectories.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use candle_core::Device;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Deserialize;
use subdiff_baselines::{
    BaselineTrainConfig, BaselineTrainer, DecisionDiffuser, DecisionTrainConfig, DiffusionPolicy,
    Learned, PolicyTrainConfig,
};
use subdiff_dataset::Dataset;
use subdiff_diffusion::{
    CloudSpec, DiffusionTrainer, GlobalScene, LocalScene, SceneConfig,
    TrainConfig as DiffusionTrainConfig, VolumeSpec,
};
use subdiff_planner::Method;
use subdiff_reachability::{ReachabilityConfig, Trainer, evaluate, split};
use subdiff_tasks::{Task, task_by_name};

use crate::collect::default_dataset;
use crate::runs::runs;
use crate::{curve, origin, report};

/// Options of `subdiff train`.
#[derive(clap::Args)]
pub struct TrainArgs {
    /// The task (names the default dataset and run folder).
    #[arg(long)]
    task: String,
    /// The training config (TOML), read over assets/configs/default.toml field by field
    /// (default: that file alone).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The dataset (default: runs/data/<task>.safetensors).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// The run folder (default: runs/train/<task>); a run there resumes.
    #[arg(long)]
    out: Option<PathBuf>,
    /// The scene features the diffuser is conditioned on (default: the config's, which is
    /// none): `global` (a 3-D CNN over the scene's SDF on a grid over the task's workspace),
    /// `local` (PointNet++ over the object's point cloud with each point's distance), or
    /// `both`. An encoder the config sets keeps its settings; one it leaves out gets the
    /// task's.
    #[arg(long, value_enum)]
    scene: Option<SceneChoice>,
    /// What to train: subgoal-diffuser (the reachability model, then the diffuser: the
    /// paper's method), straight-line (the reachability model alone, all that method has), or
    /// a baseline on the same training trajectories: diffusion-policy (into
    /// <out>/diffusion-policy) or decision-diffuser (into <out>/decision-diffuser).
    #[arg(long, default_value = "subgoal-diffuser")]
    method: Method,
}

/// Which scene encoders the diffuser has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum SceneChoice {
    /// None: the plain diffuser.
    None,
    /// The global feature alone.
    Global,
    /// The local feature alone.
    Local,
    /// Both.
    Both,
}

impl SceneChoice {
    /// Sets `config`'s encoders to this choice, an added one with `task`'s grid (its workspace)
    /// and point cloud (its surface).
    fn apply(self, config: &mut SceneConfig, task: &dyn Task) {
        let (global, local) = match self {
            Self::None => (false, false),
            Self::Global => (true, false),
            Self::Local => (false, true),
            Self::Both => (true, true),
        };
        let workspace = task.workspace();
        let surface = task.surface();
        config.global = global.then(|| {
            config.global.take().unwrap_or_else(|| GlobalScene {
                volume: VolumeSpec::over(workspace.min, workspace.max),
                cnn: Default::default(),
            })
        });
        config.local = local.then(|| {
            config.local.take().unwrap_or_else(|| {
                LocalScene::over(CloudSpec {
                    segments: surface.segments,
                    quads: surface.quads,
                    ..CloudSpec::default()
                })
            })
        });
    }
}

/// The training config file.
#[derive(Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrainConfig {
    /// Steps between checkpoints.
    #[serde(default = "default_checkpoint_every")]
    checkpoint_every: usize,
    /// The reachability model.
    #[serde(default)]
    reachability: ReachabilityConfig,
    /// The subgoal diffuser (its state and global sizes follow the dataset).
    #[serde(default)]
    diffusion: DiffusionTrainConfig,
    /// The Diffusion Policy baseline (its conditioning size follows the dataset).
    #[serde(default)]
    policy: PolicyTrainConfig,
    /// The Decision Diffuser baseline (its state size follows the dataset).
    #[serde(default)]
    decision: DecisionTrainConfig,
}

/// A task's training run when no folder is named: `runs/train/<task>`.
pub fn default_run(task: &str) -> PathBuf {
    runs(&format!("train/{task}"))
}

fn default_checkpoint_every() -> usize {
    500
}

/// The default training config, `assets/configs/default.toml`: every config file is read over
/// it.
fn default_config() -> PathBuf {
    subdiff_tasks::assets_dir()
        .join("configs")
        .join("default.toml")
}

/// The training config at `path`, field by field over the default one: a field the file does
/// not set is default.toml's (an empty file is exactly default.toml), not the library's.
fn read_config(path: &Path) -> Result<TrainConfig> {
    subdiff_planner::read_layers(&[default_config(), path.to_path_buf()])
        .context("invalid training config")
}

/// Trains (or resumes), then evaluates.
pub fn run(args: &TrainArgs) -> Result<()> {
    let config_path = args.config.clone().unwrap_or_else(default_config);
    let config = read_config(&config_path)?;
    let dataset_path = args
        .dataset
        .clone()
        .unwrap_or_else(|| default_dataset(&args.task));
    let dataset = Dataset::read(&dataset_path)?;
    let task = task_by_name(&args.task)?;
    origin::check_dataset(&dataset_path, &dataset, task.as_ref())?;
    // Every value is checked, and both stages set up, before either trains.
    anyhow::ensure!(
        config.checkpoint_every >= 1,
        "{}: checkpoint_every must be at least 1",
        config_path.display()
    );
    config
        .reachability
        .validate()
        .map_err(|p| anyhow::anyhow!("{}: reachability: {p}", config_path.display()))?;
    let out = args.out.clone().unwrap_or_else(|| default_run(&args.task));
    match args.method {
        Method::SubgoalDiffuser | Method::StraightLine => {}
        Method::DiffusionPolicy => {
            let run = BaselineRun::new(&config, &config_path, &dataset, &dataset_path, &out);
            return run.train::<DiffusionPolicy>(&config.policy);
        }
        Method::DecisionDiffuser => {
            let run = BaselineRun::new(&config, &config_path, &dataset, &dataset_path, &out);
            return run.train::<DecisionDiffuser>(&config.decision);
        }
        other => anyhow::bail!(
            "{other} has no trained model of its own (train trains subgoal-diffuser, \
             straight-line, diffusion-policy or decision-diffuser)"
        ),
    }
    let reachability_dir = out.join("reachability");
    let device = Device::Cpu;
    let mut trainer = if reachability_dir.join("checkpoint.toml").exists() {
        let trainer = Trainer::resume(&reachability_dir, &dataset, &device)?;
        let saved = ReachabilityConfig {
            steps: config.reachability.steps,
            ..trainer.model().config().clone()
        };
        ensure_same_run(
            &reachability_dir,
            saved == config.reachability,
            &config_path,
        )?;
        say!(
            "resuming {} at step {}",
            reachability_dir.display(),
            trainer.steps()
        );
        trainer
    } else {
        Trainer::new(&config.reachability, &dataset, &device)
            .with_context(|| format!("{}", dataset_path.display()))?
    };
    let diffuser = match args.method {
        Method::SubgoalDiffuser => Some(diffuser_stage(
            &config,
            &config_path,
            &dataset,
            &dataset_path,
            task.as_ref(),
            args.scene,
            &out,
        )?),
        _ => None,
    };
    say!(
        "reachability: {} parameters, {} bins, {} steps of {} pairs from {} ({} trajectories)",
        trainer.model().params().count(),
        config.reachability.bins,
        config.reachability.steps,
        config.reachability.batch_size,
        dataset_path.display(),
        dataset.len()
    );
    run_stage(
        "reachability",
        &mut trainer,
        &reachability_dir,
        config.reachability.steps as u64,
        config.checkpoint_every,
    )?;
    say!("validation of the soft-minimum temperature α (held-out pairs):");
    for alpha in [1.0, 2.0, 4.0, 8.0, 16.0] {
        let e = evaluate(&trainer.model().with_temperature(alpha), &dataset, 4000, 1)?;
        say!(
            "  α = {alpha:>4}: MAE {:5.2} steps ({:3.0}% better than a constant), precision {:.2}, recall {:.2}",
            e.mae,
            100.0 * e.improvement(),
            e.precision,
            e.recall
        );
    }
    let e = evaluate(trainer.model(), &dataset, 4000, 1)?;
    say!(
        "with the configured α = {}: held-out pairs under {} steps apart ({}): MAE {:.2} steps vs {:.2} for the best constant ({:.0}% better; target 30%)",
        config.reachability.temperature,
        config.reachability.bins,
        e.pairs,
        e.mae,
        e.constant_mae,
        100.0 * e.improvement()
    );
    say!(
        "reachable (d̂ < {}): precision {:.2}, recall {:.2} (target 0.8 each)",
        config.reachability.horizon,
        e.precision,
        e.recall
    );
    if e.far_pairs == 0 {
        say!(
            "far pairs: none (the held-out trajectories are fewer than two and shorter than {} steps)",
            config.reachability.bins
        );
    } else {
        say!(
            "far pairs ({}: {} steps or more apart, or from two trajectories): mean d̂ {:.1} steps, {:.1}% called reachable",
            e.far_pairs,
            config.reachability.bins,
            e.far_mean,
            100.0 * e.far_reachable
        );
    }

    if let Some((mut diffuser, diffusion, diffuser_dir)) = diffuser {
        let scene = &diffusion.model.scene;
        let encoders = match (&scene.global, &scene.local) {
            (None, None) => "none",
            (Some(_), None) => "global",
            (None, Some(_)) => "local",
            (Some(_), Some(_)) => "global and local",
        };
        say!(
            "subgoal diffuser: {} parameters, hierarchy {:?}, scene features: {encoders}, {} steps of {} chains",
            diffuser.model().unet().params().count(),
            diffusion.model.hierarchy,
            diffusion.steps,
            diffusion.batch_size
        );
        run_stage(
            "diffuser",
            &mut diffuser,
            &diffuser_dir,
            diffusion.steps as u64,
            config.checkpoint_every,
        )?;
    }
    Ok(())
}

/// The diffuser's stage, set up (or resumed) in `out/diffuser` before anything trains, on the
/// reachability split's training trajectories; its state size follows the dataset.
fn diffuser_stage<'a>(
    config: &TrainConfig,
    config_path: &Path,
    dataset: &'a Dataset,
    dataset_path: &Path,
    task: &dyn Task,
    scene: Option<SceneChoice>,
    out: &Path,
) -> Result<(DiffusionTrainer<'a>, DiffusionTrainConfig, PathBuf)> {
    let device = Device::Cpu;
    let mut diffusion = config.diffusion.clone();
    let d = dataset.num_keypoints() * 3;
    diffusion.model.unet.state_dim = d;
    if let Some(choice) = scene {
        choice.apply(&mut diffusion.model.scene, task);
    }
    diffusion.model.unet.global_dim = 2 * d + diffusion.model.scene.feature();
    diffusion
        .validate()
        .with_context(|| format!("{}: diffusion", config_path.display()))?;

    let ids = split(dataset, config.reachability.holdout_every, false);
    let diffuser_dir = out.join("diffuser");
    let diffuser = if diffuser_dir.join("checkpoint.toml").exists() {
        let trainer = DiffusionTrainer::resume(&diffuser_dir, dataset, ids, &device)?;
        let saved = DiffusionTrainConfig {
            steps: diffusion.steps,
            ..trainer.config().clone()
        };
        ensure_same_run(&diffuser_dir, saved == diffusion, config_path)?;
        say!(
            "resuming {} at step {}",
            diffuser_dir.display(),
            trainer.steps()
        );
        trainer
    } else {
        DiffusionTrainer::new(&diffusion, dataset, ids, &device)
            .with_context(|| format!("{}", dataset_path.display()))?
    };
    Ok((diffuser, diffusion, diffuser_dir))
}

/// Where a baseline trains: on the trajectories the diffuser trains on (the reachability
/// split's), into `<out>/<its method's folder>`.
struct BaselineRun<'a> {
    config: &'a TrainConfig,
    config_path: &'a Path,
    dataset: &'a Dataset,
    dataset_path: &'a Path,
    out: &'a Path,
}

impl<'a> BaselineRun<'a> {
    fn new(
        config: &'a TrainConfig,
        config_path: &'a Path,
        dataset: &'a Dataset,
        dataset_path: &'a Path,
        out: &'a Path,
    ) -> Self {
        Self {
            config,
            config_path,
            dataset,
            dataset_path,
            out,
        }
    }

    /// Trains (or resumes) the baseline `M` of `wanted`.
    fn train<M: Learned>(&self, wanted: &BaselineTrainConfig<M::Config>) -> Result<()> {
        wanted
            .validate()
            .with_context(|| format!("{}: {}", self.config_path.display(), M::KIND))?;
        let ids = split(self.dataset, self.config.reachability.holdout_every, false);
        let dir = self.out.join(M::KIND);
        let device = Device::Cpu;
        let mut trainer = if dir.join("checkpoint.toml").exists() {
            let trainer = BaselineTrainer::<M>::resume(&dir, self.dataset, ids, &device)?;
            let saved = BaselineTrainConfig {
                steps: wanted.steps,
                ..trainer.config().clone()
            };
            ensure_same_run(&dir, &saved == wanted, self.config_path)?;
            say!("resuming {} at step {}", dir.display(), trainer.steps());
            trainer
        } else {
            BaselineTrainer::<M>::new(wanted, self.dataset, ids, &device)
                .with_context(|| format!("{}", self.dataset_path.display()))?
        };
        say!(
            "{}, {} steps of {} samples from {}",
            trainer.model().describe(),
            wanted.steps,
            wanted.batch_size,
            self.dataset_path.display()
        );
        let total = wanted.steps as u64;
        run_stage(
            M::KIND,
            &mut trainer,
            &dir,
            total,
            self.config.checkpoint_every,
        )
    }
}

/// A run resumes only with the config it started with; its steps may grow.
fn ensure_same_run(dir: &Path, same: bool, config_path: &Path) -> Result<()> {
    anyhow::ensure!(
        same,
        "{} holds a run with another config than {} (only `steps` may change); remove it or pick another --out",
        dir.display(),
        config_path.display()
    );
    Ok(())
}

/// A model being trained step by step.
trait Stage {
    fn steps(&self) -> u64;
    fn step(&mut self) -> Result<f32>;
    fn save(&self, dir: &Path) -> Result<()>;
}

impl Stage for Trainer<'_> {
    fn steps(&self) -> u64 {
        Trainer::steps(self)
    }
    fn step(&mut self) -> Result<f32> {
        Ok(Trainer::step(self)?)
    }
    fn save(&self, dir: &Path) -> Result<()> {
        Ok(Trainer::save(self, dir)?)
    }
}

impl Stage for DiffusionTrainer<'_> {
    fn steps(&self) -> u64 {
        DiffusionTrainer::steps(self)
    }
    fn step(&mut self) -> Result<f32> {
        Ok(DiffusionTrainer::step(self)?)
    }
    fn save(&self, dir: &Path) -> Result<()> {
        Ok(DiffusionTrainer::save(self, dir)?)
    }
}

impl<M: Learned> Stage for BaselineTrainer<'_, M> {
    fn steps(&self) -> u64 {
        BaselineTrainer::steps(self)
    }
    fn step(&mut self) -> Result<f32> {
        Ok(BaselineTrainer::step(self)?)
    }
    fn save(&self, dir: &Path) -> Result<()> {
        Ok(BaselineTrainer::save(self, dir)?)
    }
}

/// Trains `stage` up to `total` steps with a progress bar, appending to `<dir>/losses.csv`
/// and checkpointing (with the losses and their plot, `losses.png`) every `checkpoint_every`
/// steps and at the end.
fn run_stage(
    name: &str,
    stage: &mut dyn Stage,
    dir: &Path,
    total: u64,
    checkpoint_every: usize,
) -> Result<()> {
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template(&format!("{name} [{{bar:30}}] {{pos}}/{{len}} steps, loss {{msg}}, {{elapsed}} elapsed, ETA {{eta}}"))
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_position(stage.steps());
    let losses_path = dir.join("losses.csv");
    let mut losses = std::fs::read_to_string(&losses_path)
        .map(|csv| curve::parse(&csv))
        .unwrap_or_default();
    let (began, start) = (Instant::now(), stage.steps());
    while stage.steps() < total {
        let loss = stage.step()?;
        anyhow::ensure!(
            loss.is_finite(),
            "{name}: the loss became {loss} at step {}",
            stage.steps()
        );
        losses.push((stage.steps(), loss));
        bar.set_message(format!("{loss:.4}"));
        bar.set_position(stage.steps());
        if stage.steps().is_multiple_of(checkpoint_every as u64) || stage.steps() == total {
            stage.save(dir)?;
            report::atomic_write(&losses_path, curve::to_csv(&losses).as_bytes())?;
            curve::write_png(
                &dir.join("losses.png"),
                &format!("{name}: training loss"),
                &losses,
            )?;
        }
    }
    bar.finish_and_clear();
    let trained = stage.steps() - start;
    if trained > 0 {
        let seconds = began.elapsed().as_secs_f64();
        say!(
            "{name}: trained {trained} steps in {seconds:.1} s ({:.1} ms a step); checkpoint in {}",
            1e3 * seconds / trained as f64,
            dir.display()
        );
    }
    Ok(())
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
        assert_eq!(quick.policy.model.horizon, 16);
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
}
