//! `subdiff demo`: the main job of `cargo xtask demo`. The Subgoal Diffuser with the shipped
//! rope models (or another method) on one rope test pair, with the plots of what happened.

use std::path::PathBuf;

use anyhow::{Context, Result};
use subdiff_planner::Method;
use subdiff_tasks::{RopeTask, Task, TestSet, run_episode_with_progress};

use crate::eval::{load_models, planner_config, shipped_models, steps_bar};
use crate::runs::runs;
use crate::{episode_plot, report};

/// Options of `subdiff demo`.
#[derive(clap::Args)]
pub struct DemoArgs {
    /// The rope test pair to run.
    #[arg(long, default_value = "s-shape")]
    pair: String,
    /// The method (as in `eval`).
    #[arg(long, default_value = "subgoal-diffuser")]
    method: Method,
    /// The planner config (default: assets/configs/planner.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The trained models (default: assets/checkpoints/rope).
    #[arg(long)]
    models: Option<PathBuf>,
    /// Control steps (default: the task's limit, 200).
    #[arg(long)]
    steps: Option<usize>,
    /// Rollout threads; 0 = one per core (at most 1024).
    #[arg(long, default_value_t = 0, value_parser = crate::threads::parse)]
    threads: usize,
    /// The output folder (default: runs/demo).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Runs the demo.
pub fn run(args: &DemoArgs) -> Result<()> {
    let task = RopeTask::new()?;
    let out = args.out.clone().unwrap_or_else(|| runs("demo"));
    std::fs::create_dir_all(&out)
        .with_context(|| format!("creating the output folder {}", out.display()))?;
    let set = TestSet::read(task.test_set_path(), &task)?;
    let pair = set
        .pairs
        .iter()
        .find(|p| p.name == args.pair)
        .with_context(|| format!("no rope pair named `{}`", args.pair))?;
    let model = task.model();
    say!(
        "rope pair `{}`: {} keypoints, {} ms control steps, {} with MPPI's K = 80, H = 10",
        pair.name,
        model.num_keypoints(),
        model.control_period() * 1e3,
        args.method
    );
    let dir = args
        .models
        .clone()
        .unwrap_or_else(|| shipped_models("rope"));
    let models = load_models(&dir, args.method, &task)?;
    let config = planner_config(args.config.as_deref())?;
    let mut planner = args.method.planner(model, &config, &models, args.threads)?;
    let bar = steps_bar(args.steps.unwrap_or(task.episode_limit()) as u64);
    let record = run_episode_with_progress(
        &task,
        planner.as_mut(),
        &task.episode(pair)?,
        args.steps,
        &mut |done, distance| {
            bar.set_position(done as u64);
            bar.set_message(format!("{}, {distance:.1} cm", pair.name));
        },
    )?;
    bar.finish_and_clear();
    for (t, d) in record.distances_cm.iter().enumerate().step_by(25) {
        // The step planned at t (the last one for the final state).
        let planned = record.steps.get(t).or(record.steps.last());
        let subgoals = planned.map_or(0, |s| s.subgoals);
        say!("  step {t:>3}: {d:6.2} cm from the goal, {subgoals} subgoals followed");
    }
    let steps = record.distances_cm.len() - 1;
    say!(
        "after {steps} steps ({:.1} s planning, of which {:.1} s generating subgoals; {:.0} ms a step): minimum distance {:.2} cm",
        record.planning_time.as_secs_f64(),
        record.generation_seconds(),
        record.planning_time.as_secs_f64() * 1e3 / steps.max(1) as f64,
        record.min_distance_cm()
    );
    report::write(
        &out,
        task.name(),
        args.method.name(),
        &[0],
        std::slice::from_ref(&record),
        &[],
    )?;
    episode_plot::write(&out.join("episode.svg"), &record)?;
    say!(
        "wrote {}/{{results.json,distances.csv,plot.svg,episode.svg}}",
        out.display()
    );
    Ok(())
}
