//! `DecisionPlanner`: the Decision Diffuser baseline in closed loop. No MPPI and no
//! simulation: every `replan` steps the model plans `plan_length` states from the observed
//! object to the goal, and at each step the inverse dynamics gives the action from the observed
//! state towards the plan's next one; the actions go to the simulator as they are (clamped
//! there like every command).

use std::sync::Arc;
use std::time::Instant;

use subdiff_baselines::DecisionDiffuser;
use subdiff_dynamics::{Observation, PhysicsState};
use subdiff_tasks::{Episode, PlanStep, Planner, PlannerError};

use crate::chain::{Generated, to_f32};
use crate::error::Error;
use crate::policy_planner::sample_seed;

/// The model, the episode's goal and the plan being followed.
pub struct DecisionPlanner {
    model: Arc<DecisionDiffuser>,
    goal: Vec<f64>,
    seed: u64,
    plan: Vec<Vec<f32>>,
    planned_at: usize,
}

impl DecisionPlanner {
    /// A planner planning with `model`.
    pub fn new(model: Arc<DecisionDiffuser>) -> Self {
        Self {
            model,
            goal: Vec::new(),
            seed: 0,
            plan: Vec::new(),
            planned_at: 0,
        }
    }
}

impl Planner for DecisionPlanner {
    fn name(&self) -> &str {
        "decision-diffuser"
    }

    fn reset(&mut self, episode: &Episode) -> Result<(), PlannerError> {
        self.goal.clone_from(&episode.goal);
        self.seed = episode.seed;
        self.plan.clear();
        Ok(())
    }

    fn plan(
        &mut self,
        observation: &Observation,
        _state: &PhysicsState,
        step: usize,
    ) -> Result<PlanStep, PlannerError> {
        let began = Instant::now();
        let current = to_f32(&observation.stacked_keypoints());
        let config = self.model.config();
        let mut generation = None;
        if self.plan.is_empty() || step - self.planned_at >= config.replan {
            self.plan =
                self.model
                    .plan(&current, &to_f32(&self.goal), sample_seed(self.seed, step))?;
            self.planned_at = step;
            // One level, no d̂ measured.
            let planned = Generated {
                chain: self.plan.clone(),
                level: 1,
                segments: Vec::new(),
            };
            generation = Some(planned.generation(&self.goal, began.elapsed().as_secs_f64()));
        }
        let next = (step - self.planned_at + 1).min(self.plan.len() - 1);
        let gripper = observation.gripper.map(|x| x as f32);
        let action = self.model.act(&current, &self.plan[next], &gripper)?;
        let command = action.map(f64::from);
        if command.iter().any(|x| !x.is_finite()) {
            let by = "the inverse dynamics";
            return Err(Error::NonFiniteCommand { by, command }.into());
        }
        Ok(PlanStep {
            command,
            subgoals: self.plan.len() - next,
            generation,
            elapsed: began.elapsed(),
        })
    }
}
