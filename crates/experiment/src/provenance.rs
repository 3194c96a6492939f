//! Provenance checks: datasets and trained models are used only for the task, and on the
//! simulation model, they were made for (the recorded [`Origin`]s against the task's own).

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use subdiff_dataset::Dataset;
use subdiff_nn::checkpoint::{self, Origin};
use subdiff_planner::{Method, Models};
use subdiff_tasks::Task;

/// The origin of what is made for `task` today: its name and its model's fingerprint.
pub fn expected(task: &dyn Task) -> Origin {
    Origin::new(task.name(), Some(&task.model().fingerprint()))
}

/// Refuses a dataset (read from `path`) collected for another task or simulation model.
pub fn check_dataset(path: &Path, dataset: &Dataset, task: &dyn Task) -> Result<()> {
    let meta = dataset.meta();
    match Origin::new(&meta.task, meta.model.as_deref()).mismatch(&expected(task)) {
        Some(problem) => Err(anyhow!("{}: a dataset {problem}", path.display())),
        None => Ok(()),
    }
}

/// Refuses the checkpoints `folders` of `dir` if one records another origin than `task`'s.
pub fn check_models(dir: &Path, folders: &[&str], task: &dyn Task) -> Result<()> {
    let expected = expected(task);
    for folder in folders {
        let path = dir.join(folder);
        if let Some(problem) = checkpoint::origin(&path)?.and_then(|o| o.mismatch(&expected)) {
            return Err(anyhow!(
                "{}: a model {problem} (pass models of this task)",
                path.display()
            ));
        }
    }
    Ok(())
}

/// The models `method` needs from `dir`, refused if made for another task or simulation.
pub fn load_models(dir: &Path, method: Method, task: &dyn Task) -> Result<Models> {
    check_models(dir, method.folders(), task)?;
    Models::load(dir, method).with_context(|| format!("loading the models of {method}"))
}
