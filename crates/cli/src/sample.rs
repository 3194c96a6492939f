//! `subdiff sample`: how good a trained diffuser's subgoals are, on held-out dataset
//! trajectories (the tenth that training never sees): the finest level's chain between a
//! truncation's first and last states against the trajectory's own states at the same
//! positions, beside the straight line between the same ends.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use candle_core::Device;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use subdiff_dataset::Dataset;
use subdiff_diffusion::SubgoalDiffuser;
use subdiff_dynamics::Simulator;
use subdiff_planner::{
    DiffuserSampler, GeneratorConfig, LevelSampler, Method, QualityRow, Resolution, Selection,
    ShapeReference, StraightLine, SubgoalGenerator, chain_quality, truncations,
};
use subdiff_reachability::{ReachabilityModel, split};
use subdiff_tasks::task_by_name;

use crate::collect::default_dataset;
use crate::paths;
use crate::train::default_run;
use subdiff_experiment::{provenance, variant};

/// Options of `subdiff sample`.
#[derive(clap::Args)]
pub struct SampleArgs {
    /// The task.
    #[arg(long)]
    task: String,
    /// The models: a training run or a shipped export holding `diffuser/` and
    /// `reachability/` (default: runs/train/<task>).
    #[arg(long)]
    run: Option<PathBuf>,
    /// The dataset whose held-out trajectories are the truth (default:
    /// runs/data/<task>.safetensors).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Truncations of held-out trajectories.
    #[arg(long, default_value_t = 100)]
    truncations: usize,
    /// Fewest steps of a truncation (the finest level has 17 states).
    #[arg(long, default_value_t = 16)]
    min_steps: usize,
    /// The level of the hierarchy measured (default: the finest).
    #[arg(long)]
    level: Option<usize>,
    /// Chains sampled per truncation (their mean, and the best of them).
    #[arg(long, default_value_t = 4)]
    chains: usize,
    /// DDIM steps per level; 0 for ancestral DDPM over all the schedule's steps.
    #[arg(long, default_value_t = 10)]
    ddim: usize,
    /// Clamp each step's estimate of the clean chain to ±this (normalised units; default: the
    /// model's `clip_denoised`).
    #[arg(long)]
    clip: Option<f64>,
    /// Seed of the truncations and the chains.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The output file (default: <run>/quality.json).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    kernels: crate::kernels::Kernels,
}

#[derive(Serialize)]
struct Quality<'a> {
    task: &'a str,
    models: String,
    sampler: String,
    truncations: usize,
    level: usize,
    chains: usize,
    diffuser: QualityRow,
    straight_line: QualityRow,
}

/// Measures both rows, prints the table and writes it to the output file.
pub fn run(args: &SampleArgs) -> Result<()> {
    args.kernels.check()?;
    anyhow::ensure!(args.chains >= 1, "--chains must be at least 1");
    let task = task_by_name(&args.task)?;
    let run = args.run.clone().unwrap_or_else(|| default_run(task.name()));
    // The output's folder is checked before the sampling, not after it.
    let out = args.out.clone().unwrap_or_else(|| run.join("quality.json"));
    paths::prepare_output_file(&out, "report")?;
    let device = Device::Cpu;
    provenance::check_models(&run, &["diffuser", "reachability"], task.as_ref())?;
    let mut model = SubgoalDiffuser::load(&run.join("diffuser"), &device)?;
    if let Some(clip) = args.clip {
        model = model.with_clip_denoised(clip);
    }
    let reach = Arc::new(ReachabilityModel::load(&run.join("reachability"), &device)?);
    let d = task.model().num_keypoints() * 3;
    anyhow::ensure!(
        model.config().unet.state_dim == d && reach.state_dim() == d,
        "{}: models of {}-value states, the {} task's have {d}",
        run.display(),
        model.config().unet.state_dim,
        task.name()
    );
    let dataset_path = args
        .dataset
        .clone()
        .unwrap_or_else(|| default_dataset(task.name()));
    let dataset = Dataset::read(&dataset_path)?;
    provenance::check_dataset(&dataset_path, &dataset, task.as_ref())?;
    let held_out = split(&dataset, reach.config().holdout_every, true);
    let truncations = truncations(
        &dataset,
        &held_out,
        args.truncations,
        args.min_steps,
        args.seed,
    );
    let hierarchy = model.config().hierarchy.clone();
    let level = args.level.unwrap_or(hierarchy.len() - 1);
    anyhow::ensure!(
        (1..hierarchy.len()).contains(&level),
        "--level must be in 1..={} (the hierarchy {hierarchy:?})",
        hierarchy.len() - 1
    );
    // The level at even positions: where the truth lies.
    let config = GeneratorConfig {
        redistribution: false,
        resolution: Resolution::Fixed(level),
        chains: 1,
        selection: Selection::First,
        ddim_steps: args.ddim,
        ..GeneratorConfig::default()
    };
    let sampler = config.sampler();
    // H from the task's planner config (at a fixed level, no d̂ decides anything).
    let horizon = variant::chosen_config(task.name(), Method::SubgoalDiffuser, None)?.horizon();
    let generator = |sampler: Box<dyn LevelSampler>| {
        SubgoalGenerator::new(sampler, reach.clone(), config.clone(), horizon)
    };
    let diffuser = generator(Box::new(DiffuserSampler::new(Arc::new(model), sampler)))?;
    let straight = generator(Box::new(StraightLine::new(hierarchy.clone())))?;

    let reference = Simulator::new(task.model())?.observe().stacked_keypoints();
    let pairs = task.rigid_pairs();
    let shape = ShapeReference {
        reference: &reference,
        pairs: &pairs,
    };
    let bar = ProgressBar::new((truncations.len() * (args.chains + 1)) as u64).with_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} chains, ETA {eta}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_message("diffuser");
    let chains = args.chains as u64;
    let diffuser_row = chain_quality(
        &diffuser,
        &dataset,
        &truncations,
        args.chains,
        &shape,
        args.seed,
        &mut || bar.inc(chains),
    )
    .with_context(|| format!("sampling from {}", run.display()))?;
    bar.set_message("straight line");
    let straight_row = chain_quality(
        &straight,
        &dataset,
        &truncations,
        1,
        &shape,
        args.seed,
        &mut || bar.inc(1),
    )?;
    bar.finish_and_clear();

    say!(
        "{} truncations (≥ {} steps) of the {} held-out trajectories of {}; {} chains each, {sampler:?}, level {level} ({} states) at even positions; models {}",
        truncations.len(),
        args.min_steps,
        held_out.len(),
        dataset_path.display(),
        args.chains,
        hierarchy[level],
        run.display()
    );
    let shape_name = match task.name() {
        "rope" => "link-length err cm",
        _ => "cover rigidity err cm",
    };
    say!(
        "{:<14} {:>14} {:>16} {:>22} {:>12}",
        "chain",
        "error cm",
        "best-of-N cm",
        shape_name,
        "largest d̂"
    );
    for (name, row) in [
        ("diffuser", &diffuser_row),
        ("straight line", &straight_row),
    ] {
        say!(
            "{name:<14} {:>14.2} {:>16.2} {:>22.3} {:>12.2}",
            row.mean.error_cm,
            row.best_error_cm,
            row.mean.shape_cm,
            row.mean.largest_distance
        );
    }
    let quality = Quality {
        task: task.name(),
        models: run.display().to_string(),
        sampler: format!("{sampler:?}"),
        truncations: truncations.len(),
        level,
        chains: args.chains,
        diffuser: diffuser_row,
        straight_line: straight_row,
    };
    subdiff_report::write_file(&out, &serde_json::to_vec_pretty(&quality)?)?;
    say!("table in {}", out.display());
    Ok(())
}
