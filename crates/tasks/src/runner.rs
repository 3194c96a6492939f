//! The episode runner: a planner in closed loop with the simulator, recording the metric.

use std::time::Duration;

use subdiff_dynamics::Simulator;

use crate::error::{Result, TaskError};
use crate::metric::distance_cm;
use crate::planner::Planner;
use crate::task::{Episode, Outcome, Task};

/// What happened in one episode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeRecord {
    /// The pair's name.
    pub name: String,
    /// Distance to the goal (cm, the metric) at the start and after each step.
    pub distances_cm: Vec<f64>,
    /// Gripper positions at the start and after each step, metres.
    pub gripper: Vec<[f64; 3]>,
    /// The keypoints at the end, K × 3 values.
    pub final_keypoints: Vec<f64>,
    /// The goal, K × 3 values.
    pub goal: Vec<f64>,
    /// Total planning time.
    pub planning_time: Duration,
    /// The task's success checks at the end, if it has any.
    pub outcome: Option<Outcome>,
}

impl EpisodeRecord {
    /// The episode's score: the minimum distance to the goal over its steps, cm.
    pub fn min_distance_cm(&self) -> f64 {
        self.distances_cm
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }
}

/// Runs `planner` on `episode` for the task's episode limit (or `steps` if given).
pub fn run_episode(
    task: &dyn Task,
    planner: &mut dyn Planner,
    episode: &Episode,
    steps: Option<usize>,
) -> Result<EpisodeRecord> {
    let name = planner.name().to_string();
    let planner_error = |step, message| TaskError::Planner {
        planner: name.clone(),
        step,
        message,
    };
    let mut sim = Simulator::new(task.model())?;
    sim.restore(&episode.start)?;
    planner
        .reset(&episode.goal, &episode.scene, episode.seed)
        .map_err(|m| planner_error(0, m))?;
    let observation = sim.observe();
    let mut record = EpisodeRecord {
        name: episode.name.clone(),
        distances_cm: vec![distance_cm(&observation.stacked_keypoints(), &episode.goal)],
        gripper: vec![observation.gripper],
        final_keypoints: Vec::new(),
        goal: episode.goal.clone(),
        planning_time: Duration::ZERO,
        outcome: None,
    };
    let mut observation = observation;
    for step in 0..steps.unwrap_or(task.episode_limit()) {
        let plan = planner
            .plan(&observation, &sim.state(), step)
            .map_err(|m| planner_error(step, m))?;
        record.planning_time += plan.elapsed;
        sim.step(plan.command)?;
        observation = sim.observe();
        record
            .distances_cm
            .push(distance_cm(&observation.stacked_keypoints(), &episode.goal));
        record.gripper.push(observation.gripper);
    }
    record.final_keypoints = observation.stacked_keypoints();
    record.outcome = task.outcome(&sim, &record.gripper, &episode.scene);
    Ok(record)
}
