//! `subdiff migrate`: records the origin (the task, and its simulation model's fingerprint) in
//! checkpoints saved before checkpoints carried one, so that `train`, `sample`, `eval` and the
//! demo can check them. A migration, not a retraining: the weights are untouched.

use std::path::PathBuf;

use anyhow::{Context, Result};
use subdiff_nn::checkpoint;
use subdiff_tasks::task_by_name;

use subdiff_experiment::provenance;

/// Options of `subdiff migrate`.
#[derive(clap::Args)]
pub struct MigrateArgs {
    /// The task the models were trained for.
    #[arg(long)]
    task: String,
    /// A models folder (a training run or an export) holding `diffuser/` and `reachability/`.
    /// The task's model must be the one they were trained on: check the model file's history.
    #[arg(long)]
    models: PathBuf,
}

/// Records the origin in each checkpoint of the folder that has none.
pub fn run(args: &MigrateArgs) -> Result<()> {
    let task = task_by_name(&args.task)?;
    let expected = provenance::expected(task.as_ref());
    let mut found = 0;
    for folder in ["diffuser", "reachability"] {
        let dir = args.models.join(folder);
        if !dir.join("checkpoint.toml").exists() {
            continue;
        }
        found += 1;
        let before = checkpoint::origin(&dir)?;
        checkpoint::set_origin(&dir, &expected)
            .with_context(|| format!("migrating {}", dir.display()))?;
        let done = if before.is_some() {
            "already records it"
        } else {
            "now records it"
        };
        say!(
            "{}: {done} (task `{}`, model {})",
            dir.display(),
            expected.task,
            expected.model.as_deref().unwrap_or("unknown")
        );
    }
    anyhow::ensure!(
        found > 0,
        "{}: no checkpoint (neither diffuser/ nor reachability/ holds a checkpoint.toml)",
        args.models.display()
    );
    Ok(())
}
