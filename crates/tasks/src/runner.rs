//! The episode runner: a planner in closed loop with the simulator, recording the metric and,
//! per control step, what the planner followed and how long it took.

use std::time::Duration;

use subdiff_dynamics::{DivergenceCause, DynamicsError, Simulator};
use subdiff_sdf::{Scene, SignedDistance};

use crate::error::{Result, TaskError};
use crate::metric::distance_cm;
use crate::planner::{Generation, Planner};
use crate::task::{Check, Episode, Outcome, Task};

/// What a planner did at one control step.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepRecord {
    /// Subgoals remaining in the chain followed, the final goal included (the last
    /// `subgoals` of the latest generation); 0 for a planner without a chain.
    pub subgoals: usize,
    /// The chain generated at this step, if one was (with its level, largest d̂ and time).
    pub generation: Option<Generation>,
    /// Time spent planning this step, generating included, seconds.
    pub seconds: f64,
}

/// What happened in one episode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeRecord {
    /// The pair's name.
    pub name: String,
    /// Distance to the goal (cm, the metric) at the start and after each step.
    pub distances_cm: Vec<f64>,
    /// Gripper positions at the start and after each step, metres.
    pub gripper: Vec<[f64; 3]>,
    /// The keypoints at the start, K × 3 values.
    #[serde(default)]
    pub start_keypoints: Vec<f64>,
    /// The keypoints at the start and after each step (K × 3 values each; empty in records
    /// kept before it was added): what the report page plays.
    #[serde(default)]
    pub trajectory: Vec<Vec<f64>>,
    /// The keypoints at the end, K × 3 values.
    pub final_keypoints: Vec<f64>,
    /// The goal, K × 3 values.
    pub goal: Vec<f64>,
    /// Total planning time.
    pub planning_time: Duration,
    /// Per control step, what the planner followed.
    #[serde(default)]
    pub steps: Vec<StepRecord>,
    /// The task's success checks at the end, if it has any (a diverged episode fails them).
    pub outcome: Option<Outcome>,
    /// How the simulation diverged, if a command drove it to: the episode ended there, its
    /// distances and final keypoints those of the last stable state.
    #[serde(default)]
    pub diverged: Option<String>,
}

impl EpisodeRecord {
    /// The episode's score: the minimum distance to the goal over its steps, cm.
    pub fn min_distance_cm(&self) -> f64 {
        self.distances_cm
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }

    /// The time spent generating subgoal chains, seconds.
    pub fn generation_seconds(&self) -> f64 {
        self.steps
            .iter()
            .filter_map(|s| s.generation.as_ref().map(|g| g.seconds))
            .fold(0.0, |total, s| total + s) // (an empty `sum` of f64 is −0.0)
    }
}

/// An episode against its obstacles alone (not the floor or the table): how close the gripper
/// came and how many generated subgoal keypoints lie inside one.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ObstacleMeasures {
    /// The gripper's smallest signed distance to an obstacle along its path, metres
    /// (negative: it entered one).
    pub gripper_clearance: f64,
    /// Keypoints of every generated chain inside an obstacle (signed distance below 0).
    pub subgoal_keypoints_inside: usize,
    /// Keypoints of every generated chain.
    pub subgoal_keypoints: usize,
}

impl EpisodeRecord {
    /// The episode's [`ObstacleMeasures`] against `obstacles`; `None` if there are none.
    pub fn obstacle_measures(&self, obstacles: &Scene) -> Option<ObstacleMeasures> {
        if obstacles.shapes().is_empty() {
            return None;
        }
        let gripper_clearance = self
            .gripper
            .iter()
            .map(|&p| obstacles.distance(p))
            .fold(f64::INFINITY, f64::min);
        let keypoints: Vec<[f64; 3]> = self
            .steps
            .iter()
            .filter_map(|s| s.generation.as_ref())
            .flat_map(|g| &g.chain)
            .flat_map(|state| state.chunks_exact(3).map(|k| [k[0], k[1], k[2]]))
            .collect();
        Some(ObstacleMeasures {
            gripper_clearance,
            subgoal_keypoints_inside: keypoints
                .iter()
                .filter(|&&k| obstacles.distance(k) < 0.0)
                .count(),
            subgoal_keypoints: keypoints.len(),
        })
    }
}

/// Runs `planner` on `episode` for the task's episode limit (or `steps` if given).
pub fn run_episode(
    task: &dyn Task,
    planner: &mut dyn Planner,
    episode: &Episode,
    steps: Option<usize>,
) -> Result<EpisodeRecord> {
    run_episode_with_progress(task, planner, episode, steps, &mut |_, _| {})
}

/// [`run_episode`], telling `progress` after each control step how many are done and the
/// distance to the goal (cm).
pub fn run_episode_with_progress(
    task: &dyn Task,
    planner: &mut dyn Planner,
    episode: &Episode,
    steps: Option<usize>,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<EpisodeRecord> {
    let name = planner.name().to_string();
    let planner_error = |step, source| TaskError::Planner {
        planner: name.clone(),
        step,
        source,
    };
    let mut sim = Simulator::new(task.model())?;
    sim.restore(&episode.start)?;
    planner.reset(episode).map_err(|e| planner_error(0, e))?;
    let mut observation = sim.observe();
    let mut record = EpisodeRecord {
        name: episode.name.clone(),
        distances_cm: vec![distance_cm(&observation.stacked_keypoints(), &episode.goal)],
        gripper: vec![observation.gripper],
        start_keypoints: observation.stacked_keypoints(),
        trajectory: vec![observation.stacked_keypoints()],
        final_keypoints: Vec::new(),
        goal: episode.goal.clone(),
        planning_time: Duration::ZERO,
        steps: Vec::new(),
        outcome: None,
        diverged: None,
    };
    for step in 0..steps.unwrap_or(task.episode_limit()) {
        // The state planned from is also the one to fall back on if the step diverges.
        let stable = sim.state();
        let plan = planner
            .plan(&observation, &stable, step)
            .map_err(|e| planner_error(step, e))?;
        record.planning_time += plan.elapsed;
        record.steps.push(StepRecord {
            subgoals: plan.subgoals,
            generation: plan.generation,
            seconds: plan.elapsed.as_secs_f64(),
        });
        match sim.step(plan.command) {
            Ok(_) => {}
            // A finite command that the physics cannot follow is the planner's failure, not
            // the run's: the episode ends in the last stable state, its checks failed.
            Err(DynamicsError::Diverged(divergence))
                if divergence.cause != DivergenceCause::NonFiniteControl =>
            {
                sim.restore(&stable)?;
                record.diverged = Some(divergence.to_string());
                break;
            }
            Err(err) => return Err(err.into()),
        }
        observation = sim.observe();
        let keypoints = observation.stacked_keypoints();
        let distance = distance_cm(&keypoints, &episode.goal);
        record.trajectory.push(keypoints);
        record.distances_cm.push(distance);
        record.gripper.push(observation.gripper);
        progress(step + 1, distance);
    }
    record.final_keypoints = observation.stacked_keypoints();
    record.outcome = task.outcome(&sim, &record.gripper, &episode.scene);
    if let (Some(outcome), Some(divergence)) = (&mut record.outcome, &record.diverged) {
        outcome.checks.push(Check {
            name: format!("stable simulation, control steps run ({divergence})"),
            value: (record.distances_cm.len() - 1) as f64,
            passed: false,
        });
    }
    Ok(record)
}
