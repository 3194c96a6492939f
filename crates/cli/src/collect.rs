//! `subdiff collect` and `subdiff merge`: the random-policy dataset.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use subdiff_dataset::Dataset;
use subdiff_tasks::{
    CollectPlan, RandomPolicyConfig, TestSet, closes_on_table, collect, coverage, task_by_name,
};

use crate::paths;
use subdiff_experiment::runs;

/// Options of `subdiff collect`.
#[derive(clap::Args)]
pub struct CollectArgs {
    /// The task.
    #[arg(long)]
    task: String,
    /// Trajectories in the whole run.
    #[arg(long, default_value_t = 10_000)]
    episodes: usize,
    /// Control steps per trajectory.
    #[arg(long, default_value_t = 100)]
    steps: usize,
    /// The run's seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Collect only shard i of n (ids ≡ i mod n), written as its own file; `subdiff merge`
    /// joins the shards.
    #[arg(long, value_parser = crate::shard::parse, default_value = "0/1")]
    shard: (usize, usize),
    /// The output file (default: runs/data/<task>.safetensors, or <task>.shard-i-of-n...).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads; 0 = one per core (at most 1024).
    #[arg(long, default_value_t = 0, value_parser = crate::threads::parse)]
    threads: usize,
    /// The fraction of the random policy's target draws that are turns of the object about its
    /// joint (the notebook's spine; 0: the paper's policy). Recorded in the dataset.
    #[arg(long, default_value_t = 0.0)]
    turns: f64,
    /// Trajectories per chunk file (what an interruption can lose at most; at least 1).
    #[arg(long, default_value_t = 250, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    chunk_size: usize,
}

/// A task's dataset when no file is named: `runs/data/<task>.safetensors`.
pub fn default_dataset(task: &str) -> PathBuf {
    runs(&format!("data/{task}.safetensors"))
}

/// Collects, then reports throughput and the coverage of the test goals.
pub fn run(args: &CollectArgs) -> Result<()> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build_global()
        .context("starting the worker threads")?;
    let task = task_by_name(&args.task)?;
    let out = args.out.clone().unwrap_or_else(|| match args.shard {
        (0, 1) => default_dataset(task.name()),
        (i, n) => runs(&format!(
            "data/{}.shard-{i}-of-{n}.safetensors",
            task.name()
        )),
    });
    paths::prepare_output_file(&out, "dataset")?;
    let config = RandomPolicyConfig {
        steps: args.steps,
        turn_fraction: args.turns,
        ..RandomPolicyConfig::default()
    };
    let plan = CollectPlan {
        episodes: args.episodes,
        seed: args.seed,
        shard: args.shard,
        chunk_size: args.chunk_size,
    };
    let total = (0..args.episodes)
        .filter(|id| id % args.shard.1 == args.shard.0)
        .count();
    let bar = ProgressBar::new(total as u64).with_style(
        ProgressStyle::with_template(
            "collect {msg} [{bar:30}] {pos}/{len} trajectories, {elapsed} elapsed, ETA {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_message(task.name().to_string());
    let parts = subdiff_tasks::parts_dir(&out);
    if parts.is_dir() {
        let chunks = std::fs::read_dir(&parts).map_or(0, |entries| {
            entries
                .filter(|e| {
                    e.as_ref()
                        .is_ok_and(|e| e.path().extension() == Some("safetensors".as_ref()))
                })
                .count()
        });
        say!(
            "resuming from {}: {chunks} finished chunk(s) of {} trajectories are kept",
            parts.display(),
            args.chunk_size
        );
    }
    let began = Instant::now();
    // The workers report out of order: the bar shows the most done so far.
    let dataset = collect(task.as_ref(), &config, &plan, &out, &|done| {
        bar.set_position(bar.position().max(done as u64))
    })?;
    bar.finish_and_clear();
    let seconds = began.elapsed().as_secs_f64();
    say!(
        "wrote {}: {} trajectories x {} steps in {seconds:.1} s ({:.1} trajectories/s, {} threads)",
        out.display(),
        dataset.len(),
        dataset.steps(),
        dataset.len() as f64 / seconds,
        rayon::current_num_threads()
    );
    if let Ok(set) = TestSet::read(task.test_set_path(), task.as_ref()) {
        print_coverage(&set, &dataset);
    }
    Ok(())
}

fn print_coverage(set: &TestSet, dataset: &Dataset) {
    let goals: Vec<Vec<f64>> = set.pairs.iter().map(|p| p.goal.clone()).collect();
    say!("coverage: distance from each test goal to the nearest dataset state");
    for (pair, d) in set.pairs.iter().zip(coverage(dataset, &goals)) {
        say!("{:>16}: {d:6.2} cm", pair.name);
    }
    if dataset.meta().task == "notebook" {
        let closes = |i: usize| {
            let states: Vec<Vec<f64>> = (0..=dataset.steps())
                .map(|t| dataset.state(i, t).iter().map(|&v| f64::from(v)).collect())
                .collect();
            closes_on_table(states.iter().map(Vec::as_slice))
        };
        let closings = (0..dataset.len()).filter(|&i| closes(i)).count();
        say!(
            "closings: {closings} of {} trajectories close the notebook on the table (from 90° \
             or more open to within 15° of closed)",
            dataset.len()
        );
    }
}

/// Options of `subdiff coverage`.
#[derive(clap::Args)]
pub struct CoverageArgs {
    /// The dataset.
    #[arg(long)]
    dataset: PathBuf,
    /// The test set (default: the dataset's task's, in assets/testsets/).
    #[arg(long)]
    pairs: Option<PathBuf>,
}

/// Prints, for each test goal, the distance to the nearest state of a dataset.
pub fn coverage_report(args: &CoverageArgs) -> Result<()> {
    let dataset = Dataset::read(&args.dataset)?;
    let task = task_by_name(&dataset.meta().task)?;
    let path = args.pairs.clone().unwrap_or_else(|| task.test_set_path());
    anyhow::ensure!(
        dataset.num_keypoints() == task.model().num_keypoints(),
        "{}: {} keypoints a state, but the {} task has {}",
        args.dataset.display(),
        dataset.num_keypoints(),
        task.name(),
        task.model().num_keypoints()
    );
    let set = TestSet::read(&path, task.as_ref())?;
    print_coverage(&set, &dataset);
    Ok(())
}

/// Options of `subdiff merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The merged file.
    #[arg(long)]
    out: PathBuf,
    /// The shards (datasets of one collection run).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
}

/// Merges shards into one dataset, in id order.
pub fn merge(args: &MergeArgs) -> Result<()> {
    let parts = args
        .inputs
        .iter()
        .map(Dataset::read)
        .collect::<Result<Vec<_>, _>>()?;
    let merged = Dataset::merge(parts)?;
    if merged.is_empty() {
        bail!("the shards hold no trajectory");
    }
    merged.write(&args.out)?;
    say!(
        "wrote {}: {} trajectories",
        args.out.display(),
        merged.len()
    );
    Ok(())
}
