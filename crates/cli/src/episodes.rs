//! One method's episodes on a task's test pairs: each run in closed loop and kept, or taken
//! from those kept under the same key (what `eval` and `table` share).

use std::path::Path;

use anyhow::{Context, Result};
use indicatif::ProgressBar;
use subdiff_planner::{Method, PlannerConfig};
use subdiff_tasks::{
    EpisodeRecord, ObstacleMeasures, Planner, Task, TestPair, run_episode_with_progress,
};

use crate::eval::load_models;
use crate::kept::{Keeper, Slot};

/// A method's planner on a task, with its kept episodes.
pub struct Episodes<'a> {
    task: &'a dyn Task,
    planner: Box<dyn Planner>,
    keeper: Keeper,
    steps: usize,
}

impl<'a> Episodes<'a> {
    /// `method` with `config` and the models in `models_dir` on `task` (`threads` rollout
    /// workers), `steps` control steps an episode, kept by `keeper` (made for the same).
    pub fn new(
        task: &'a dyn Task,
        method: Method,
        config: &PlannerConfig,
        models_dir: &Path,
        threads: usize,
        keeper: Keeper,
        steps: usize,
    ) -> Result<Self> {
        let models = load_models(models_dir, method, task)?;
        let planner = method.planner(task.model(), config, &models, threads)?;
        Ok(Self {
            task,
            planner,
            keeper,
            steps,
        })
    }

    /// The planner's name.
    pub fn planner_name(&self) -> &str {
        self.planner.name()
    }

    /// Where the episodes are kept.
    pub fn kept_dir(&self) -> &Path {
        self.keeper.dir()
    }

    /// The key of `pair` at `seed` (no file read).
    pub fn key(&self, pair: &TestPair, seed: u64) -> String {
        self.keeper.key(pair, seed, self.steps)
    }

    /// The slot of `pair` at `seed`: its key, and its record if kept.
    pub fn slot(&self, pair: &TestPair, seed: u64) -> Slot {
        self.keeper.slot(pair, seed, self.steps)
    }

    /// The episode of `slot` (`pair` at `seed`): its kept record, or run now, `bar` advancing
    /// over its steps from where it stands, and kept. Returns it and whether it was kept.
    pub fn get(
        &mut self,
        mut slot: Slot,
        pair: &TestPair,
        seed: u64,
        bar: &ProgressBar,
    ) -> Result<(EpisodeRecord, bool)> {
        let before = bar.position();
        let result = match slot.kept.take() {
            Some(record) => (record, true),
            None => {
                let mut episode = self.task.episode(pair)?;
                episode.seed = episode.seed.wrapping_add(seed);
                let mut step_done = |done: usize, distance: f64| {
                    bar.set_position(before + done as u64);
                    bar.set_message(format!("{} seed {seed}, {distance:.1} cm", pair.name));
                };
                let record = run_episode_with_progress(
                    self.task,
                    self.planner.as_mut(),
                    &episode,
                    Some(self.steps),
                    &mut step_done,
                )
                .with_context(|| format!("pair `{}`", pair.name))?;
                self.keeper.keep(&slot, &record)?;
                (record, false)
            }
        };
        bar.set_position(before + self.steps as u64);
        Ok(result)
    }
}

/// The line that reports an episode: its score, its times, its failed checks and its
/// obstacle measures, and whether it was kept.
pub fn line(
    record: &EpisodeRecord,
    seed: u64,
    measures: Option<ObstacleMeasures>,
    kept: bool,
) -> String {
    let diverged = record.diverged.as_ref().map_or(String::new(), |d| {
        format!("; ended early: the simulation {d}")
    });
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
    let against = measures.map_or(String::new(), |m| {
        format!(
            "; obstacle clearance {:.2} cm, subgoal keypoints inside {} of {}",
            100.0 * m.gripper_clearance,
            m.subgoal_keypoints_inside,
            m.subgoal_keypoints
        )
    });
    format!(
        "{:>16} seed {seed}: min distance {:5.2} cm (final {:5.2} cm; {:.1} s generating, {:.1} s planning){diverged}{checks}{against}{}",
        record.name,
        record.min_distance_cm(),
        record.distances_cm.last().unwrap_or(&f64::NAN),
        record.generation_seconds(),
        record.planning_time.as_secs_f64(),
        if kept { " (kept)" } else { "" },
    )
}
