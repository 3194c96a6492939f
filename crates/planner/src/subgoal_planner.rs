//! `SubgoalPlanner`: the MPC loop of the paper's 4.3. Every `regenerate_every` control steps
//! (10) the chain is made anew from the current observation by a [`SubgoalSource`]; in
//! between, the [`ChainTracker`] follows it, dropping the subgoals it reaches.

use std::time::Instant;

use subdiff_dynamics::{Observation, PhysicsState};
use subdiff_tasks::{Episode, PlanStep, Planner, PlannerError};

use crate::source::SubgoalSource;
use crate::stream::stream;
use crate::tracker::ChainTracker;

/// A subgoal source in closed loop with the chain tracker.
pub struct SubgoalPlanner {
    name: String,
    source: Box<dyn SubgoalSource>,
    tracker: ChainTracker,
    regenerate_every: usize,
    seed: u64,
}

impl SubgoalPlanner {
    /// `source` regenerating every `regenerate_every` steps (at least 1), tracked by
    /// `tracker`; `name` names it in reports.
    pub fn new(
        name: &str,
        source: Box<dyn SubgoalSource>,
        tracker: ChainTracker,
        regenerate_every: usize,
    ) -> Self {
        Self {
            name: name.to_string(),
            source,
            tracker,
            regenerate_every: regenerate_every.max(1),
            seed: 0,
        }
    }
}

impl Planner for SubgoalPlanner {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, episode: &Episode) -> Result<(), PlannerError> {
        self.tracker
            .reset(&episode.goal, &episode.scene, episode.seed)?;
        self.source.reset(episode)?;
        self.seed = episode.seed;
        Ok(())
    }

    fn plan(
        &mut self,
        observation: &Observation,
        state: &PhysicsState,
        step: usize,
    ) -> Result<PlanStep, PlannerError> {
        let began = Instant::now();
        let observed = observation.stacked_keypoints();
        self.source.observe(&observed, step);
        let generation = if step.is_multiple_of(self.regenerate_every) {
            // Each regeneration draws a stream of its own.
            let seed = stream(self.seed, step as u64 + 1);
            let generation = self.source.generate(&observed, seed)?;
            self.tracker.follow(generation.chain.clone())?;
            Some(generation)
        } else {
            None
        };
        let command = self.tracker.command(&observed, state)?;
        Ok(PlanStep {
            command,
            subgoals: self.tracker.remaining().len(),
            generation,
            elapsed: began.elapsed(),
        })
    }
}
