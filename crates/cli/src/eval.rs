//! `subdiff eval`: runs a method on a task's test pairs in closed loop and reports the paper's
//! metric (per pair the minimum distance to the goal over the episode, then mean ± std).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use subdiff_mppi::{GoalSetConfig, MppiConfig};
use subdiff_planner::MppiPlanner;
use subdiff_tasks::{
    EpisodeRecord, Planner, Task, TestSet, metric::mean_std, run_episode, task_by_name,
};

use crate::report;

/// Options of `subdiff eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// The task.
    #[arg(long)]
    task: String,
    /// The method: `mppi` (MPPI alone, the paper's parameters).
    #[arg(long, default_value = "mppi")]
    method: String,
    /// The test set (default: assets/testsets/<task>.toml).
    #[arg(long)]
    pairs: Option<PathBuf>,
    /// Only the pairs with these names (comma-separated).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Added to each pair's seed for the planner's noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Control steps per episode (default: the task's limit).
    #[arg(long)]
    steps: Option<usize>,
    /// Rollout threads; 0 = one per core.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// The output folder (default: runs/eval/<task>-<method>).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// A task's test set (from `pairs`, or the task's own), kept to the pairs named in `only`
/// when it names any.
pub fn read_pairs(task: &dyn Task, pairs: Option<&Path>, only: &[String]) -> Result<TestSet> {
    let path = pairs.map_or_else(|| task.test_set_path(), Path::to_path_buf);
    let state_len = task.model().num_keypoints() * 3;
    let mut set = TestSet::read(&path, task.name(), state_len)?;
    if !only.is_empty() {
        set.pairs.retain(|p| only.contains(&p.name));
        if set.pairs.is_empty() {
            bail!("no pair of {} is named {only:?}", path.display());
        }
    }
    Ok(set)
}

/// Runs the evaluation and writes `results.json`, `distances.csv` and `plot.svg` (plus each
/// episode in `episodes/`, from which an interrupted run resumes).
pub fn run(args: &EvalArgs) -> Result<()> {
    let task = task_by_name(&args.task)?;
    let set = read_pairs(task.as_ref(), args.pairs.as_deref(), &args.only)?;
    let mut planner: Box<dyn Planner> = match args.method.as_str() {
        "mppi" => Box::new(
            MppiPlanner::new(
                task.model(),
                MppiConfig::default(),
                GoalSetConfig::default(),
                args.threads,
            )
            .map_err(anyhow::Error::msg)?,
        ),
        other => bail!("unknown method `{other}` (known: mppi)"),
    };
    let steps = args.steps.unwrap_or(task.episode_limit());
    let bar = ProgressBar::new((set.pairs.len() * steps) as u64).with_style(
        ProgressStyle::with_template(
            "{msg:>16} [{bar:30}] {pos}/{len} steps, {elapsed} elapsed, ETA {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let out = args.out.clone().unwrap_or_else(|| {
        Path::new("runs/eval").join(format!("{}-{}", task.name(), planner.name()))
    });
    // Each finished episode is kept in `<out>/episodes/`, so that an interrupted evaluation
    // resumes where it stopped; a kept episode counts only for the same pair, seed and length.
    let episodes = out.join("episodes");
    std::fs::create_dir_all(&episodes)
        .with_context(|| format!("creating {}", episodes.display()))?;
    let mut records = Vec::new();
    for pair in &set.pairs {
        bar.set_message(pair.name.clone());
        let mut episode = task.episode(pair)?;
        episode.seed = episode.seed.wrapping_add(args.seed);
        let kept = episodes.join(format!(
            "{}-seed{}-steps{steps}.json",
            pair.name, episode.seed
        ));
        let record = match std::fs::read(&kept)
            .ok()
            .and_then(|b| serde_json::from_slice::<EpisodeRecord>(&b).ok())
        {
            Some(record) if record.goal == episode.goal => record,
            _ => {
                let record = run_episode(task.as_ref(), planner.as_mut(), &episode, Some(steps))
                    .with_context(|| format!("pair `{}`", pair.name))?;
                report::atomic_write(&kept, &serde_json::to_vec(&record)?)?;
                record
            }
        };
        bar.inc(steps as u64);
        // `println` through the bar, so that lines show without a terminal too.
        let checks = record.outcome.as_ref().map_or(String::new(), |outcome| {
            let failed: Vec<String> = outcome
                .checks
                .iter()
                .filter(|c| !c.passed)
                .map(|c| format!("{} = {:.3}", c.name, c.value))
                .collect();
            if failed.is_empty() {
                "; success".into()
            } else {
                format!("; failed: {}", failed.join(", "))
            }
        });
        bar.suspend(|| {
            println!(
                "{:>16}: min distance {:5.2} cm (final {:5.2} cm){checks}",
                record.name,
                record.min_distance_cm(),
                record.distances_cm.last().unwrap_or(&f64::NAN)
            )
        });
        records.push(record);
    }
    bar.finish_and_clear();
    let scores: Vec<f64> = records.iter().map(EpisodeRecord::min_distance_cm).collect();
    let (mean, std) = mean_std(&scores);
    report::write(&out, task.name(), planner.name(), &records)
        .with_context(|| format!("writing {}", out.display()))?;
    println!(
        "{} on {}: {mean:.1} ± {std:.1} cm over {} pairs (minimum distance to the goal, as in Table 1)",
        planner.name(),
        task.name(),
        records.len()
    );
    let outcomes: Vec<bool> = records
        .iter()
        .filter_map(|r| r.outcome.as_ref().map(|o| o.success()))
        .collect();
    if !outcomes.is_empty() {
        let successes = outcomes.iter().filter(|&&s| s).count();
        println!("task success: {successes} of {} pairs", outcomes.len());
    }
    println!(
        "wrote {}/{{results.json,distances.csv,plot.svg}}",
        out.display()
    );
    Ok(())
}
