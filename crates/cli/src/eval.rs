//! `subdiff eval`: runs a method on a task's test pairs in closed loop and reports the paper's
//! metric (per pair the minimum distance to the goal over the episode, then mean ± std).

use std::path::PathBuf;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use subdiff_experiment::table::read_pairs;
use subdiff_experiment::variant::{chosen_config, shipped_models};
use subdiff_experiment::{Episodes, Store, runs};
use subdiff_planner::Method;
use subdiff_report::{episode_plot, page, results};
use subdiff_sdf::Scene;
use subdiff_tasks::task_by_name;

use crate::episodes;

/// Options of `subdiff eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// The task.
    #[arg(long)]
    task: String,
    /// The method: mppi (MPPI alone), subgoal-diffuser (the paper's method), straight-line or
    /// oracle (the same tracker with straight-line or goal-script subgoals).
    #[arg(long, default_value = "mppi")]
    method: Method,
    /// The planner config (TOML; default: assets/configs/planner.toml, the tracker settings
    /// chosen on the rope validation set, with, for the Subgoal Diffuser, the task's own
    /// planner-<task>.toml read over it where it has one; an empty file gives the library's
    /// defaults, the paper's values).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The trained models, a folder holding `diffuser/` and `reachability/` (default:
    /// assets/checkpoints/<task>, the shipped export).
    #[arg(long)]
    models: Option<PathBuf>,
    /// The test set (default: assets/testsets/<task>.toml).
    #[arg(long)]
    pairs: Option<PathBuf>,
    /// Only the pairs with these names (comma-separated).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Seeds, each added to every pair's own seed for the planner's streams: one episode per
    /// pair and seed (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "0")]
    seeds: Vec<u64>,
    /// Control steps per episode (default: the task's limit).
    #[arg(long)]
    steps: Option<usize>,
    /// Rollout threads; 0 = one per core (at most 1024).
    #[arg(long, default_value_t = 0, value_parser = crate::threads::parse)]
    threads: usize,
    /// The output folder (default: runs/eval/<task>-<method>).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    kernels: crate::kernels::Kernels,
}

/// A progress bar over `total` control steps, its message the episode and its distance.
pub fn steps_bar(total: u64) -> ProgressBar {
    ProgressBar::new(total).with_style(
        ProgressStyle::with_template(
            "{msg:>32} [{bar:30}] {pos}/{len} steps, {elapsed} elapsed, ETA {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    )
}

/// Runs the evaluation and writes `results.json`, `distances.csv`, `plot.svg` and
/// `report.html` (plus each episode and its plot in `episodes/`, from which an interrupted run
/// resumes).
pub fn run(args: &EvalArgs) -> Result<()> {
    args.kernels.check()?;
    anyhow::ensure!(!args.seeds.is_empty(), "--seeds needs at least one seed");
    let task = task_by_name(&args.task)?;
    let set = read_pairs(task.as_ref(), args.pairs.as_deref(), &args.only)?;
    let config = chosen_config(&args.task, args.method, args.config.as_deref())?;
    let models_dir = args
        .models
        .clone()
        .unwrap_or_else(|| shipped_models(task.name()));
    let steps = args.steps.unwrap_or(task.episode_limit());
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| runs(&format!("eval/{}-{}", task.name(), args.method.name())));
    // Each finished episode is kept in `<out>/episodes/` under the key of all that decides
    // it, so that an interrupted (or repeated) evaluation recomputes only what would change.
    let store = Store::new(
        &out.join("episodes"),
        task.as_ref(),
        args.method,
        &config,
        &models_dir,
    )?
    .with_attachment("svg", episode_plot::write);
    let mut episodes = Episodes::new(
        task.as_ref(),
        args.method,
        &config,
        &models_dir,
        args.threads,
        store,
        steps,
    )?;
    let slots: Vec<_> = args
        .seeds
        .iter()
        .flat_map(|&seed| set.pairs.iter().map(move |pair| (seed, pair)))
        .map(|(seed, pair)| (seed, pair, episodes.slot(pair, seed)))
        .collect();
    let kept = slots
        .iter()
        .filter(|(_, _, slot)| slot.kept.is_some())
        .count();
    if kept > 0 {
        say!(
            "resuming from {}: {kept} of {} episodes kept (same method, config, models, pair, seed and length)",
            episodes.kept_dir().display(),
            slots.len()
        );
    }
    // Measures against the obstacles alone (not the floor or the table), per pair.
    let obstacles = set
        .pairs
        .iter()
        .map(|pair| Ok((pair.name.as_str(), task.obstacles(pair)?)))
        .collect::<Result<std::collections::HashMap<_, _>>>()?;
    let bar = steps_bar((slots.len() * steps) as u64);
    let mut records = Vec::new();
    let mut measures = Vec::new();
    for (seed, pair, slot) in slots {
        bar.set_message(format!("{} seed {seed}", pair.name));
        let before = bar.position();
        let mut step_done = |done: usize, distance: f64| {
            bar.set_position(before + done as u64);
            bar.set_message(format!("{} seed {seed}, {distance:.1} cm", pair.name));
        };
        let (record, kept) = episodes.get(slot, pair, seed, &mut step_done)?;
        bar.set_position(before + steps as u64);
        let measured = record.obstacle_measures(&obstacles[pair.name.as_str()]);
        // `println` through the bar, so that lines show without a terminal too.
        bar.suspend(|| say!("{}", episodes::line(&record, seed, measured, kept)));
        records.push(record);
        measures.push(measured);
    }
    bar.finish_and_clear();
    let name = episodes.planner_name().to_string();
    let (mean, std) = results::write(&out, task.name(), &name, &args.seeds, &records, &measures)
        .with_context(|| format!("writing {}", out.display()))?;
    let scenes: Vec<&Scene> = records
        .iter()
        .map(|record| &obstacles[record.name.as_str()])
        .collect();
    let page = out.join("report.html");
    page::write(&page, task.as_ref(), &name, &args.seeds, &records, &scenes)
        .with_context(|| format!("writing {}", page.display()))?;
    say!(
        "{name} on {}: {mean:.2} ± {std:.2} cm over {} pairs × {} seeds (minimum distance to the goal, as in Table 1)",
        task.name(),
        set.pairs.len(),
        args.seeds.len()
    );
    let outcomes: Vec<bool> = records
        .iter()
        .filter_map(|r| r.outcome.as_ref().map(|o| o.success()))
        .collect();
    if !outcomes.is_empty() {
        let successes = outcomes.iter().filter(|&&s| s).count();
        say!("task success: {successes} of {} episodes", outcomes.len());
    }
    let diverged = records.iter().filter(|r| r.diverged.is_some()).count();
    if diverged > 0 {
        say!("the simulation diverged in {diverged} episodes (each ended there, a failure)");
    }
    if let Some(summary) = results::ObstacleSummary::of(&measures) {
        say!("{summary}");
    }
    say!(
        "wrote {}/{{results.json,distances.csv,plot.svg,report.html}}",
        out.display()
    );
    Ok(())
}
