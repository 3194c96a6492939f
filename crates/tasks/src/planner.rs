//! The `Planner` trait: how methods plug into the episode runner and the evaluation harness.

use std::time::Duration;

use subdiff_dynamics::{Observation, PhysicsState};
use subdiff_sdf::Scene;

/// What a planner returns at each control step.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanStep {
    /// The command u_t: the gripper's displacement, metres.
    pub command: [f64; 3],
    /// The subgoal chain the planner is following (remaining subgoals, final goal last), if
    /// it has one.
    pub subgoals: Option<Vec<Vec<f64>>>,
    /// Time spent planning this step.
    pub elapsed: Duration,
}

/// A closed-loop controller for the tasks.
pub trait Planner {
    /// A short name for reports (`mppi`, `subgoal-diffuser`, …).
    fn name(&self) -> &str;

    /// Prepares an episode towards `goal` (K × 3 values) in `scene`; `seed` seeds its streams.
    fn reset(&mut self, goal: &[f64], scene: &Scene, seed: u64) -> Result<(), String>;

    /// The command for control step `step`, from what is observed and the full physics state
    /// (for rollouts in the simulator).
    fn plan(
        &mut self,
        observation: &Observation,
        state: &PhysicsState,
        step: usize,
    ) -> Result<PlanStep, String>;
}
