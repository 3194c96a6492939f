//! `subdiff demo`: the main job of `cargo xtask demo`. The Subgoal Diffuser with a task's
//! shipped models (or another method) on one of its test pairs, the rope's by default, with
//! the plots of what happened.

use std::path::PathBuf;

use anyhow::{Context, Result};
use subdiff_planner::Method;
use subdiff_tasks::{TestSet, run_episode_with_progress, task_by_name};

use subdiff_experiment::provenance::load_models;
use subdiff_experiment::runs;
use subdiff_experiment::variant::{chosen_config, shipped_models};
use subdiff_report::{episode_plot, page, results};

use crate::eval::steps_bar;

/// Options of `subdiff demo`.
#[derive(clap::Args)]
pub struct DemoArgs {
    /// The task.
    #[arg(long, default_value = "rope")]
    task: String,
    /// The test pair to run (default: the rope's s-shape; another task's first pair).
    #[arg(long)]
    pair: Option<String>,
    /// The method (as in `eval`).
    #[arg(long, default_value = "subgoal-diffuser")]
    method: Method,
    /// The planner config (default: the task's chosen one, as in `eval`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The trained models (default: assets/checkpoints/<task>).
    #[arg(long)]
    models: Option<PathBuf>,
    /// Control steps (default: the task's limit: the rope's 200, the notebook's 350).
    #[arg(long)]
    steps: Option<usize>,
    /// Rollout threads; 0 = one per core (at most 1024).
    #[arg(long, default_value_t = 0, value_parser = crate::threads::parse)]
    threads: usize,
    /// The output folder (default: runs/demo).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    kernels: crate::kernels::Kernels,
}

/// Runs the demo.
pub fn run(args: &DemoArgs) -> Result<()> {
    args.kernels.check()?;
    let task = task_by_name(&args.task)?;
    let task = task.as_ref();
    let out = args.out.clone().unwrap_or_else(|| runs("demo"));
    std::fs::create_dir_all(&out)
        .with_context(|| format!("creating the output folder {}", out.display()))?;
    let set = TestSet::read(task.test_set_path(), task)?;
    let pair = match (&args.pair, task.name()) {
        (Some(name), _) => set.pairs.iter().find(|p| &p.name == name),
        (None, "rope") => set.pairs.iter().find(|p| p.name == "s-shape"),
        (None, _) => set.pairs.first(),
    };
    let pair = pair.with_context(|| {
        let name = args.pair.as_deref().unwrap_or("(the default)");
        format!("no {} pair named `{name}`", task.name())
    })?;
    let model = task.model();
    let config = chosen_config(task.name(), args.method, args.config.as_deref())?;
    say!(
        "{} pair `{}`: {} keypoints, {} ms control steps, {} with MPPI's K = {}, H = {}",
        task.name(),
        pair.name,
        model.num_keypoints(),
        model.control_period() * 1e3,
        args.method,
        config.mppi.num_samples,
        config.mppi.horizon
    );
    let dir = args
        .models
        .clone()
        .unwrap_or_else(|| shipped_models(task.name()));
    let models = load_models(&dir, args.method, task)?;
    let mut planner = args.method.planner(model, &config, &models, args.threads)?;
    let bar = steps_bar(args.steps.unwrap_or(task.episode_limit()) as u64);
    let record = run_episode_with_progress(
        task,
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
    results::write(
        &out,
        task.name(),
        args.method.name(),
        &[0],
        std::slice::from_ref(&record),
        &[],
    )?;
    episode_plot::write(&out.join("episode.svg"), &record)?;
    let page = out.join("report.html");
    let scene = task.obstacles(pair)?;
    page::write(&page, task, args.method.name(), &[0], &[record], &[&scene])
        .with_context(|| format!("writing {}", page.display()))?;
    say!(
        "wrote {}/{{results.json,distances.csv,plot.svg,episode.svg,report.html}}",
        out.display()
    );
    Ok(())
}
