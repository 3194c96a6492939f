//! `MppiPlanner`: MPPI alone (the paper's baseline): the [`ChainTracker`] with the goal as a
//! one-element chain, the paper's parameters.

use std::time::Instant;

use subdiff_dynamics::{Model, Observation, PhysicsState};
use subdiff_mppi::{GoalSetConfig, MppiConfig, ReachRule};
use subdiff_tasks::{Episode, PlanStep, Planner, PlannerError};

use crate::error::Result;
use crate::tracker::ChainTracker;

/// MPPI towards the final goal only.
pub struct MppiPlanner {
    tracker: ChainTracker,
}

impl MppiPlanner {
    /// A planner simulating `model` on `threads` workers (0: one per core).
    pub fn new(
        model: &Model,
        config: MppiConfig,
        goal_set: GoalSetConfig,
        threads: usize,
    ) -> Result<Self> {
        let tracker = ChainTracker::new(model, config, goal_set, ReachRule::default(), threads)?;
        Ok(Self { tracker })
    }
}

impl Planner for MppiPlanner {
    fn name(&self) -> &str {
        "mppi"
    }

    fn reset(&mut self, episode: &Episode) -> Result<(), PlannerError> {
        Ok(self
            .tracker
            .reset(&episode.goal, &episode.scene, episode.seed)?)
    }

    fn plan(
        &mut self,
        observation: &Observation,
        state: &PhysicsState,
        _step: usize,
    ) -> Result<PlanStep, PlannerError> {
        let began = Instant::now();
        let command = self
            .tracker
            .command(&observation.stacked_keypoints(), state)?;
        Ok(PlanStep {
            command,
            subgoals: self.tracker.remaining().len(),
            generation: None,
            elapsed: began.elapsed(),
        })
    }
}
