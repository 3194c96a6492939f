//! `subdiff train`: trains the reachability model, then the subgoal diffuser, from a dataset
//! (with `--method straight-line`, the reachability model alone; with `diffusion-policy` or
//! `decision-diffuser`, that baseline), each with a progress bar, a loss curve (`losses.csv`,
//! `losses.png`), checkpoints and resumption; prints the reachability evaluation on held-out
//! trajectories.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use subdiff_baselines::{
    BaselineTrainConfig, BaselineTrainer, DecisionDiffuser, DiffusionPolicy, Learned,
};
use subdiff_dataset::Dataset;
use subdiff_diffusion::DiffusionTrainer;
use subdiff_experiment::training::{self, Scene, Trained};
use subdiff_experiment::{provenance, runs, variant};
use subdiff_nn::{KernelLevel, Trainer};
use subdiff_planner::Method;
use subdiff_reachability::{ReachabilityTrainer, evaluate, split};
use subdiff_report::curve;
use subdiff_tasks::task_by_name;

use crate::collect::default_dataset;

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
    #[command(flatten)]
    kernels: crate::kernels::Kernels,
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

impl From<SceneChoice> for Scene {
    fn from(choice: SceneChoice) -> Self {
        match choice {
            SceneChoice::None => Scene::None,
            SceneChoice::Global => Scene::Global,
            SceneChoice::Local => Scene::Local,
            SceneChoice::Both => Scene::Both,
        }
    }
}

/// A task's training run when no folder is named: `runs/train/<task>`.
pub fn default_run(task: &str) -> PathBuf {
    runs(&format!("train/{task}"))
}

/// Trains (or resumes), then evaluates.
pub fn run(args: &TrainArgs) -> Result<()> {
    let level = args.kernels.check()?;
    let config_path = args.config.clone().unwrap_or_else(training::default_config);
    let config = training::read_config(&config_path)?;
    let dataset_path = args
        .dataset
        .clone()
        .unwrap_or_else(|| default_dataset(&args.task));
    let dataset = Dataset::read(&dataset_path)?;
    let task = task_by_name(&args.task)?;
    provenance::check_dataset(&dataset_path, &dataset, task.as_ref())?;
    let out = args.out.clone().unwrap_or_else(|| default_run(&args.task));
    // The trajectories the diffuser and the baselines train on: the reachability split's.
    let ids = || split(&dataset, config.reachability.holdout_every, false);
    let run = Run {
        level,
        checkpoint_every: config.checkpoint_every,
        config_path: &config_path,
        dataset_path: &dataset_path,
    };
    match args.method {
        Method::SubgoalDiffuser | Method::StraightLine => {}
        Method::DiffusionPolicy => {
            return run.baseline::<DiffusionPolicy>(&config.policy, &dataset, ids(), &out);
        }
        Method::DecisionDiffuser => {
            return run.baseline::<DecisionDiffuser>(&config.decision, &dataset, ids(), &out);
        }
        other => anyhow::bail!(
            "{other} has no trained model of its own (train trains subgoal-diffuser, \
             straight-line, diffusion-policy or decision-diffuser)"
        ),
    }
    // Both stages are set up, every value checked, before either trains.
    let reachability_dir = out.join("reachability");
    let mut trainer: ReachabilityTrainer =
        run.open(&reachability_dir, &config.reachability, &dataset)?;
    let diffuser = match args.method {
        Method::SubgoalDiffuser => {
            let diffusion = training::diffusion_config(
                &config.diffusion,
                &dataset,
                task.as_ref(),
                args.scene.map(Scene::from),
            )
            .with_context(|| format!("{}: diffusion", config_path.display()))?;
            let dir = out.join("diffuser");
            let trainer: DiffusionTrainer = run.open(&dir, &diffusion, (&dataset, ids()))?;
            Some((trainer, diffusion, dir))
        }
        _ => None,
    };
    say!("matrix products on {}", run.level);
    say!(
        "reachability: {} parameters, {} bins, {} steps of {} pairs from {} ({} trajectories)",
        trainer.model().params().count(),
        config.reachability.bins,
        config.reachability.steps,
        config.reachability.batch_size,
        dataset_path.display(),
        dataset.len()
    );
    let budget = ReachabilityTrainer::budget(&config.reachability);
    run.train("reachability", &mut trainer, &reachability_dir, budget)?;
    // H, the threshold of d̂ < H, as the task's planner config has it.
    let horizon = variant::chosen_config(task.name(), Method::SubgoalDiffuser, None)?.horizon();
    say!("validation of the soft-minimum temperature α (held-out pairs):");
    for alpha in [1.0, 2.0, 4.0, 8.0, 16.0] {
        let model = trainer.model().with_temperature(alpha);
        let e = evaluate(&model, &dataset, 4000, horizon, 1)?;
        say!(
            "  α = {alpha:>4}: MAE {:5.2} steps ({:3.0}% better than a constant), precision {:.2}, recall {:.2}",
            e.mae,
            100.0 * e.improvement(),
            e.precision,
            e.recall
        );
    }
    let e = evaluate(trainer.model(), &dataset, 4000, horizon, 1)?;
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
        "reachable (d̂ < H = {horizon}, the planner config's): precision {:.2}, recall {:.2} (target 0.8 each)",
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

    if let Some((mut diffuser, diffusion, dir)) = diffuser {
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
        let budget = DiffusionTrainer::budget(&diffusion);
        run.train("diffuser", &mut diffuser, &dir, budget)?;
    }
    Ok(())
}

/// What every stage of one `train` shares: its checkpoint interval and its files, for messages.
struct Run<'a> {
    /// The kernel level it trains at.
    level: KernelLevel,
    checkpoint_every: usize,
    config_path: &'a Path,
    dataset_path: &'a Path,
}

impl Run<'_> {
    /// The stage in `dir`, resumed (of the same config, its steps aside) or started.
    fn open<T: Trainer>(&self, dir: &Path, config: &T::Config, data: T::Data) -> Result<T>
    where
        T::Error: std::error::Error + Send + Sync + 'static,
    {
        let (trainer, resumed) = training::open::<T>(dir, config, data)
            .with_context(|| format!("training with {}", self.config_path.display()))?;
        if resumed {
            say!("resuming {} at step {}", dir.display(), trainer.steps());
        }
        Ok(trainer)
    }

    /// Trains `trainer` in `dir` to `total` steps with a progress bar and a loss curve.
    fn train<T: Trainer>(&self, name: &str, trainer: &mut T, dir: &Path, total: u64) -> Result<()>
    where
        T::Error: std::error::Error + Send + Sync + 'static,
    {
        let mut bar = Bar {
            name: name.to_string(),
            bar: ProgressBar::hidden(),
        };
        let Trained { steps, seconds } =
            training::train(name, trainer, dir, total, self.checkpoint_every, &mut bar)?;
        bar.bar.finish_and_clear();
        if steps > 0 {
            say!(
                "{name}: trained {steps} steps in {seconds:.1} s ({:.1} ms a step); checkpoint in {}",
                1e3 * seconds / steps as f64,
                dir.display()
            );
        }
        Ok(())
    }

    /// Trains (or resumes) the baseline `M` of `wanted` on the trajectories `ids`, into
    /// `<out>/<its method's folder>`.
    fn baseline<M: Learned>(
        &self,
        wanted: &BaselineTrainConfig<M::Config>,
        dataset: &Dataset,
        ids: Vec<usize>,
        out: &Path,
    ) -> Result<()> {
        wanted
            .validate()
            .with_context(|| format!("{}: {}", self.config_path.display(), M::KIND))?;
        let dir = out.join(M::KIND);
        let mut trainer: BaselineTrainer<M> = self.open(&dir, wanted, (dataset, ids))?;
        say!(
            "{}, {} steps of {} samples from {}, matrix products on {}",
            trainer.model().describe(),
            wanted.steps,
            wanted.batch_size,
            self.dataset_path.display(),
            self.level
        );
        self.train(
            M::KIND,
            &mut trainer,
            &dir,
            BaselineTrainer::<M>::budget(wanted),
        )
    }
}

/// A stage's progress: a bar over its steps with the last loss; the loss curve, `losses.png`,
/// drawn at each checkpoint.
struct Bar {
    name: String,
    bar: ProgressBar,
}

impl training::Progress for Bar {
    fn start(&mut self, name: &str, from: u64, total: u64) {
        self.bar = ProgressBar::new(total).with_style(
            ProgressStyle::with_template(&format!("{name} [{{bar:30}}] {{pos}}/{{len}} steps, loss {{msg}}, {{elapsed}} elapsed, ETA {{eta}}"))
                .expect("a valid template")
                .progress_chars("=> "),
        );
        self.bar.set_position(from);
    }

    fn step(&mut self, steps: u64, loss: f32) {
        self.bar.set_message(format!("{loss:.4}"));
        self.bar.set_position(steps);
    }

    fn checkpoint(&mut self, dir: &Path, losses: &[(u64, f32)]) -> Result<()> {
        let title = format!("{}: training loss", self.name);
        curve::write_png(&dir.join("losses.png"), &title, losses)
    }
}
