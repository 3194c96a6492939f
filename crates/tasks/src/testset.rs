//! Test sets: a task's start/goal pairs ([`TestPair`]) stored as TOML under
//! `assets/testsets/`, every pair checked against the task when read.

use std::path::Path;

use serde::{Deserialize, Serialize};

use subdiff_dynamics::Simulator;

use crate::error::{Result, TaskError};
use crate::pair::TestPair;
use crate::script::MAX_START_STEPS;
use crate::task::Task;

/// Checks `pair`'s obstacles (placed in the scratch simulator `scratch`: bodies that exist and
/// poses within the task's reach) and both scripts (see [`TestSet::read`]); `initial` is
/// the gripper's position in the model's initial state, where the start script begins.
fn check_pair(
    pair: &TestPair,
    task: &dyn Task,
    scratch: &mut Simulator,
    initial: [f64; 3],
) -> Result<(), String> {
    let reach = task.script_reach();
    for obstacle in &pair.obstacles {
        let inside = (0..3)
            .all(|c| reach.min[c] <= obstacle.position[c] && obstacle.position[c] <= reach.max[c]);
        if !inside {
            return Err(format!(
                "obstacle `{}` at {:?} is outside the task's reach",
                obstacle.body, obstacle.position
            ));
        }
        scratch
            .set_mocap_pose(&obstacle.body, obstacle.position, obstacle.orientation)
            .map_err(|e| format!("obstacle `{}`: {e}", obstacle.body))?;
    }
    let max_delta = task.model().control().max_delta;
    let scripts = [
        ("start", &pair.start, initial, MAX_START_STEPS),
        (
            "goal_script",
            &pair.goal_script,
            pair.start.end(initial),
            task.episode_limit(),
        ),
    ];
    for (name, script, from, limit) in scripts {
        script
            .check_reach(&reach)
            .and_then(|()| script.controls(from, max_delta, limit).map(drop))
            .map_err(|p| format!("{name}: {p}"))?;
    }
    Ok(())
}

/// The test pairs of one task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestSet {
    /// The task's name.
    pub task: String,
    /// The pairs.
    pub pairs: Vec<TestPair>,
}

impl TestSet {
    /// Reads a test set of `task`, checking every pair before any runs: goals of the task's
    /// K × 3 finite values; scripts with finite waypoints inside the task's
    /// [`script_reach`](Task::script_reach), the start script within [`MAX_START_STEPS`] and
    /// the goal script within the episode limit.
    pub fn read(path: impl AsRef<Path>, task: &dyn Task) -> Result<Self> {
        let path = path.as_ref();
        let problem = |problem: String| TaskError::TestSet {
            path: path.to_path_buf(),
            problem,
        };
        let text = std::fs::read_to_string(path).map_err(|source| TaskError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let set: Self = toml::from_str(&text).map_err(|err| problem(err.to_string()))?;
        if set.task != task.name() {
            return Err(problem(format!(
                "a test set of task `{}`, not `{}`",
                set.task,
                task.name()
            )));
        }
        if set.pairs.is_empty() {
            return Err(problem("no pairs".into()));
        }
        let state_len = task.model().num_keypoints() * 3;
        let mut scratch = Simulator::new(task.model())?;
        let initial = scratch.observe().gripper;
        for pair in &set.pairs {
            if pair.goal.len() != state_len || !pair.goal.iter().all(|x| x.is_finite()) {
                return Err(problem(format!(
                    "pair `{}`: the goal needs {state_len} finite values",
                    pair.name
                )));
            }
            check_pair(pair, task, &mut scratch, initial)
                .map_err(|p| problem(format!("pair `{}`: {p}", pair.name)))?;
        }
        Ok(set)
    }

    /// Writes the test set atomically.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let io = |source| TaskError::Io {
            path: path.to_path_buf(),
            source,
        };
        let text = toml::to_string(self).map_err(|err| TaskError::TestSet {
            path: path.to_path_buf(),
            problem: err.to_string(),
        })?;
        subdiff_files::write(path, text.as_bytes()).map_err(io)
    }
}
