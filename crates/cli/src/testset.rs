//! `subdiff testset`: (re)generates a task's test pairs by simulation.

use std::path::PathBuf;

use anyhow::Result;
use subdiff_tasks::{TestSet, metric::distance_cm, task_by_name};

/// Options of `subdiff testset`.
#[derive(clap::Args)]
pub struct TestSetArgs {
    /// The task.
    #[arg(long)]
    task: String,
    /// The validation set instead (assets/testsets/<task>-validation.toml): pairs by other
    /// rules, for choosing settings.
    #[arg(long)]
    validation: bool,
    /// The pairs whose obstacles stand in the way (assets/testsets/<task>-obstacles.toml; with
    /// --validation, <task>-obstacles-validation.toml).
    #[arg(long)]
    obstacles: bool,
    /// The 50 pairs for statistics instead (assets/testsets/<task>-50.toml): random scripted
    /// motions at the authored pairs' start-to-goal distances.
    #[arg(long, conflicts_with_all = ["validation", "obstacles"])]
    fifty: bool,
    /// Where to write (default: assets/testsets/<task>.toml, or the file the flags above
    /// name).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an existing file. Test sets are frozen once a method has run on them: a new
    /// set goes in a new file.
    #[arg(long)]
    force: bool,
}

/// Generates and writes the test set, printing each pair's start-to-goal distance.
pub fn run(args: &TestSetArgs) -> Result<()> {
    let task = task_by_name(&args.task)?;
    let path =
        args.out
            .clone()
            .unwrap_or_else(|| match (args.fifty, args.obstacles, args.validation) {
                (true, _, _) => task.statistics_set_path(),
                (false, true, validation) => task.obstacle_set_path(validation),
                (false, false, true) => task.validation_set_path(),
                (false, false, false) => task.test_set_path(),
            });
    anyhow::ensure!(
        args.force || !path.exists(),
        "{} exists: test sets are frozen once a method has run on them; write a new set with \
         --out, or replace this one with --force",
        path.display()
    );
    let pairs = match (args.fifty, args.obstacles, args.validation) {
        (true, _, _) => task.generate_statistics_pairs()?,
        (false, true, validation) => task.generate_obstacle_pairs(validation)?,
        (false, false, true) => task.generate_validation_pairs()?,
        (false, false, false) => task.generate_pairs()?,
    };
    for pair in &pairs {
        let episode = task.episode(pair)?;
        let start = &episode.goal_path[0];
        let steps = episode.goal_path.len() - 1;
        say!(
            "{:>16}: start {:5.1} cm from the goal; the script reaches it in {steps} steps",
            pair.name,
            distance_cm(start, &pair.goal)
        );
    }
    TestSet {
        task: task.name().to_string(),
        pairs,
    }
    .write(&path)?;
    say!("wrote {}", path.display());
    Ok(())
}
