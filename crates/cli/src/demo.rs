//! `subdiff demo`: the main job of `cargo xtask demo`. MPPI alone (the paper's parameters) on
//! one rope test pair, with the plot of what happened.

use std::path::PathBuf;

use anyhow::{Context, Result};
use subdiff_mppi::{GoalSetConfig, MppiConfig};
use subdiff_planner::MppiPlanner;
use subdiff_tasks::{RopeTask, Task, TestSet, run_episode};

use crate::report;

/// Options of `subdiff demo`.
#[derive(clap::Args)]
pub struct DemoArgs {
    /// The rope test pair to run.
    #[arg(long, default_value = "s-shape")]
    pair: String,
    /// Control steps (default: the task's limit, 200).
    #[arg(long)]
    steps: Option<usize>,
    /// Rollout threads; 0 = one per core.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// The output folder.
    #[arg(long, default_value = "runs/demo")]
    out: PathBuf,
}

/// Runs the demo.
pub fn run(args: &DemoArgs) -> Result<()> {
    let task = RopeTask::new()?;
    let set = TestSet::read(
        task.test_set_path(),
        task.name(),
        task.model().num_keypoints() * 3,
    )?;
    let pair = set
        .pairs
        .iter()
        .find(|p| p.name == args.pair)
        .with_context(|| format!("no rope pair named `{}`", args.pair))?;
    let model = task.model();
    println!(
        "rope pair `{}`: {} keypoints, {} ms control steps, MPPI alone with K = 80, H = 10",
        pair.name,
        model.num_keypoints(),
        model.control_period() * 1e3
    );
    let mut planner = MppiPlanner::new(
        model,
        MppiConfig::default(),
        GoalSetConfig::default(),
        args.threads,
    )
    .map_err(anyhow::Error::msg)?;
    let record = run_episode(&task, &mut planner, &task.episode(pair)?, args.steps)?;
    for (t, d) in record.distances_cm.iter().enumerate().step_by(25) {
        println!("  step {t:>3}: {d:6.2} cm from the goal");
    }
    let steps = record.distances_cm.len() - 1;
    println!(
        "after {steps} steps ({:.1} s planning, {:.0} ms a step): minimum distance {:.2} cm",
        record.planning_time.as_secs_f64(),
        record.planning_time.as_secs_f64() * 1e3 / steps.max(1) as f64,
        record.min_distance_cm()
    );
    report::write(
        &args.out,
        task.name(),
        "mppi",
        std::slice::from_ref(&record),
    )?;
    println!(
        "wrote {}/{{results.json,distances.csv,plot.svg}}",
        args.out.display()
    );
    Ok(())
}
