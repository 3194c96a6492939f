//! The `Planner` trait: how methods plug into the episode runner and the evaluation harness.

use std::time::Duration;

use subdiff_dynamics::{Observation, PhysicsState};

use crate::error::PlannerError;
use crate::task::Episode;

/// A subgoal chain generated at one control step.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Generation {
    /// The chain, o_cur excluded, the final goal last (K × 3 values each, metres).
    pub chain: Vec<Vec<f64>>,
    /// The level of the hierarchy it was taken from (0: the goal alone).
    pub level: usize,
    /// The largest d̂ between consecutive states of the chain (o_cur first), control steps.
    pub max_distance: f64,
    /// Time spent generating it, seconds.
    pub seconds: f64,
}

/// What a planner returns at each control step.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanStep {
    /// The command u_t: the gripper's displacement, metres.
    pub command: [f64; 3],
    /// How many subgoals of the chain being followed remain, the final goal included: the
    /// last `subgoals` of the latest [`Generation`] (0 for a planner without a chain).
    pub subgoals: usize,
    /// The chain generated at this step, if one was.
    pub generation: Option<Generation>,
    /// Time spent planning this step (generating included).
    pub elapsed: Duration,
}

/// A closed-loop controller for the tasks.
pub trait Planner {
    /// A short name for reports (`mppi`, `subgoal-diffuser`, …).
    fn name(&self) -> &str;

    /// Prepares `episode` (its goal, scene and seed; `goal_path` for planners that read it).
    fn reset(&mut self, episode: &Episode) -> Result<(), PlannerError>;

    /// The command for control step `step`, from what is observed and the full physics state
    /// (for rollouts in the simulator).
    fn plan(
        &mut self,
        observation: &Observation,
        state: &PhysicsState,
        step: usize,
    ) -> Result<PlanStep, PlannerError>;
}
