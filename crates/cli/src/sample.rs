//! `subdiff sample`: subgoal chains from a trained diffuser for a task's test pairs, coarse to
//! fine, and how plausible they are: each subgoal's distance to the nearest dataset state,
//! against the straight line from start to goal at the same positions (what a planner
//! without the diffuser would interpolate).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use candle_core::Device;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use subdiff_dataset::Dataset;
use subdiff_diffusion::{Sampler, SubgoalDiffuser};
use subdiff_tasks::metric::mean_std;
use subdiff_tasks::{coverage, task_by_name};

use crate::collect::default_dataset;
use crate::eval::read_pairs;
use crate::report;
use crate::train::default_run;

/// Options of `subdiff sample`.
#[derive(clap::Args)]
pub struct SampleArgs {
    /// The task.
    #[arg(long)]
    task: String,
    /// The training run (default: runs/train/<task>); its `diffuser/` checkpoint is used.
    #[arg(long)]
    run: Option<PathBuf>,
    /// The dataset the distances are measured against (default: runs/data/<task>.safetensors).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// The test set (default: assets/testsets/<task>.toml).
    #[arg(long)]
    pairs: Option<PathBuf>,
    /// Only the pairs with these names (comma-separated).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Chains per pair, each an independent descent of the hierarchy.
    #[arg(long, default_value_t = 4)]
    chains: usize,
    /// DDIM steps per level; 0 for ancestral DDPM over all the schedule's steps.
    #[arg(long, default_value_t = 10)]
    ddim: usize,
    /// Clamp each step's estimate of the clean chain to ±this (normalised units; default: the
    /// model's `clip_denoised`).
    #[arg(long)]
    clip: Option<f64>,
    /// Seed of the first chain.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The output file (default: <run>/samples.json).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Serialize)]
struct PairSamples {
    name: String,
    start: Vec<f32>,
    goal: Vec<f32>,
    /// Per chain, every level of the hierarchy, `[levels][M_l][D]`, metres.
    chains: Vec<Vec<Vec<Vec<f32>>>>,
    /// Mean distance of the finest level's inner subgoals to the nearest dataset state.
    diffuser_cm: f64,
    /// The same for the straight line at the same positions.
    straight_cm: f64,
}

#[derive(Serialize)]
struct Samples<'a> {
    task: &'a str,
    checkpoint: String,
    sampler: String,
    pairs: Vec<PairSamples>,
}

/// Samples the chains, prints the distances and writes them to the output file.
pub fn run(args: &SampleArgs) -> Result<()> {
    let task = task_by_name(&args.task)?;
    let set = read_pairs(task.as_ref(), args.pairs.as_deref(), &args.only)?;
    let run = args.run.clone().unwrap_or_else(|| default_run(task.name()));
    let checkpoint = run.join("diffuser");
    let mut model = SubgoalDiffuser::load(&checkpoint, &Device::Cpu)?;
    if let Some(clip) = args.clip {
        model = model.with_clip_denoised(clip);
    }
    let d = task.model().num_keypoints() * 3;
    if model.config().unet.state_dim != d {
        bail!(
            "{}: a diffuser of {}-value states, the {} task's have {d}",
            checkpoint.display(),
            model.config().unet.state_dim,
            task.name()
        );
    }
    let dataset_path = args
        .dataset
        .clone()
        .unwrap_or_else(|| default_dataset(task.name()));
    let dataset = Dataset::read(&dataset_path)?;
    let sampler = match args.ddim {
        0 => Sampler::Ddpm,
        n => Sampler::Ddim(n),
    };
    let bar = ProgressBar::new((set.pairs.len() * args.chains) as u64).with_style(
        ProgressStyle::with_template("{msg:>16} [{bar:30}] {pos}/{len} chains, ETA {eta}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let mut pairs = Vec::new();
    for pair in &set.pairs {
        bar.set_message(pair.name.clone());
        let mut sim = task.start(pair.seed)?;
        pair.start.play(&pair.name, &mut sim, usize::MAX)?;
        let start: Vec<f32> = sim
            .observe()
            .stacked_keypoints()
            .iter()
            .map(|&v| v as f32)
            .collect();
        let goal: Vec<f32> = pair.goal.iter().map(|&v| v as f32).collect();
        let mut chains = Vec::new();
        for c in 0..args.chains {
            let seed = args.seed.wrapping_add(c as u64);
            let levels = model
                .sample_hierarchy(&start, &goal, None, sampler, seed)
                .with_context(|| format!("pair `{}`", pair.name))?;
            chains.push(levels);
            bar.inc(1);
        }
        let finest = |chain: &Vec<Vec<Vec<f32>>>| -> Vec<Vec<f64>> {
            let level = &chain[chain.len() - 1];
            level[1..level.len() - 1]
                .iter()
                .map(|s| s.iter().map(|&v| f64::from(v)).collect())
                .collect()
        };
        let subgoals: Vec<Vec<f64>> = chains.iter().flat_map(finest).collect();
        let m = chains[0].last().map_or(2, Vec::len);
        let straight: Vec<Vec<f64>> = (1..m - 1)
            .map(|j| {
                let t = j as f64 / (m - 1) as f64;
                start
                    .iter()
                    .zip(&goal)
                    .map(|(&a, &b)| f64::from(a) + t * f64::from(b - a))
                    .collect()
            })
            .collect();
        let mean = |goals: &[Vec<f64>]| mean_std(&coverage(&dataset, goals)).0;
        pairs.push(PairSamples {
            name: pair.name.clone(),
            diffuser_cm: mean(&subgoals),
            straight_cm: mean(&straight),
            start,
            goal,
            chains,
        });
    }
    bar.finish_and_clear();

    println!(
        "{} chains a pair, {sampler:?}, from {}: mean distance of the finest level's subgoals to the nearest state of {}",
        args.chains,
        checkpoint.display(),
        dataset_path.display()
    );
    println!(
        "{:>16}  {:>12}  {:>14}",
        "pair", "diffuser cm", "straight cm"
    );
    for p in &pairs {
        println!(
            "{:>16}  {:>12.2}  {:>14.2}",
            p.name, p.diffuser_cm, p.straight_cm
        );
    }
    let column = |f: fn(&PairSamples) -> f64| mean_std(&pairs.iter().map(f).collect::<Vec<_>>());
    let ((dm, ds), (sm, ss)) = (column(|p| p.diffuser_cm), column(|p| p.straight_cm));
    println!(
        "{:>16}  {dm:>6.2} ± {ds:<4.2}  {sm:>8.2} ± {ss:<4.2}",
        "mean ± std"
    );

    let out = args.out.clone().unwrap_or_else(|| run.join("samples.json"));
    let samples = Samples {
        task: task.name(),
        checkpoint: checkpoint.display().to_string(),
        sampler: format!("{sampler:?}"),
        pairs,
    };
    report::atomic_write(&out, &serde_json::to_vec(&samples)?)?;
    println!("chains in {}", out.display());
    Ok(())
}
