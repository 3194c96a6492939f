//! One method's episodes on a task's test pairs: each run in closed loop and kept, or taken
//! from those kept under the same key (what `eval` and `table` share).

use std::path::Path;

use anyhow::{Context, Result};
use subdiff_planner::{Method, PlannerConfig};
use subdiff_tasks::{EpisodeRecord, Planner, Task, TestPair, run_episode_with_progress};

use crate::store::{Slot, Store};
use crate::variant;

/// A method's planner on a task, with its kept episodes.
pub struct Episodes<'a> {
    task: &'a dyn Task,
    planner: Box<dyn Planner>,
    store: Store,
    steps: usize,
}

impl<'a> Episodes<'a> {
    /// `method` with `config` and the models in `models_dir` on `task` (`threads` rollout
    /// workers), `steps` control steps an episode, kept by `store` (made for the same).
    pub fn new(
        task: &'a dyn Task,
        method: Method,
        config: &PlannerConfig,
        models_dir: &Path,
        threads: usize,
        store: Store,
        steps: usize,
    ) -> Result<Self> {
        let planner = variant::planner(task, method, config, models_dir, threads)?;
        Ok(Self {
            task,
            planner,
            store,
            steps,
        })
    }

    /// The planner's name.
    pub fn planner_name(&self) -> &str {
        self.planner.name()
    }

    /// Where the episodes are kept.
    pub fn kept_dir(&self) -> &Path {
        self.store.dir()
    }

    /// Control steps an episode.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The key of `pair` at `seed` (no file read).
    pub fn key(&self, pair: &TestPair, seed: u64) -> String {
        self.store.key(pair, seed, self.steps)
    }

    /// The slot of `pair` at `seed`: its key, and its record if kept.
    pub fn slot(&self, pair: &TestPair, seed: u64) -> Slot {
        self.store.slot(pair, seed, self.steps)
    }

    /// The episode of `slot` (`pair` at `seed`): its kept record, or run now (`step_done`
    /// told the steps done and the distance after each) and kept. Returns it and whether it
    /// was kept.
    pub fn get(
        &mut self,
        mut slot: Slot,
        pair: &TestPair,
        seed: u64,
        step_done: &mut dyn FnMut(usize, f64),
    ) -> Result<(EpisodeRecord, bool)> {
        if let Some(record) = slot.kept.take() {
            return Ok((record, true));
        }
        let mut episode = self.task.episode(pair)?;
        episode.seed = pair.episode_seed(seed);
        let record = run_episode_with_progress(
            self.task,
            self.planner.as_mut(),
            &episode,
            Some(self.steps),
            step_done,
        )
        .with_context(|| format!("pair `{}`", pair.name))?;
        self.store.keep(&slot, &record)?;
        Ok((record, false))
    }
}
