//! `PolicyPlanner`: the Diffusion Policy baseline in closed loop. No MPPI and no simulation:
//! every `execute` steps the policy samples a chunk of actions from the latest observations
//! and the goal, and the first `execute` of them go to the simulator as they are (clamped there
//! like every command).

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;

use subdiff_baselines::DiffusionPolicy;
use subdiff_dynamics::{Observation, PhysicsState};
use subdiff_tasks::{Episode, PlanStep, Planner, PlannerError};

use crate::chain::to_f32;
use crate::error::Error;

/// The policy, its observation history and the actions of its current chunk.
pub struct PolicyPlanner {
    policy: Arc<DiffusionPolicy>,
    goal: Vec<f32>,
    seed: u64,
    history: VecDeque<Vec<f32>>,
    queue: VecDeque<[f64; 3]>,
}

impl PolicyPlanner {
    /// A planner acting by `policy`.
    pub fn new(policy: Arc<DiffusionPolicy>) -> Self {
        Self {
            policy,
            goal: Vec::new(),
            seed: 0,
            history: VecDeque::new(),
            queue: VecDeque::new(),
        }
    }
}

impl Planner for PolicyPlanner {
    fn name(&self) -> &str {
        "diffusion-policy"
    }

    fn reset(&mut self, episode: &Episode) -> Result<(), PlannerError> {
        self.goal = to_f32(&episode.goal);
        self.seed = episode.seed;
        self.history.clear();
        self.queue.clear();
        Ok(())
    }

    fn plan(
        &mut self,
        observation: &Observation,
        _state: &PhysicsState,
        step: usize,
    ) -> Result<PlanStep, PlannerError> {
        let began = Instant::now();
        let observed: Vec<f32> = observation
            .stacked_keypoints()
            .iter()
            .chain(&observation.gripper)
            .map(|&x| x as f32)
            .collect();
        let config = self.policy.config();
        // The first observation stands in for those before the episode.
        while self.history.len() < config.observations {
            self.history.push_back(observed.clone());
        }
        self.history.push_back(observed);
        self.history.pop_front();
        if self.queue.is_empty() {
            let history: Vec<Vec<f32>> = self.history.iter().cloned().collect();
            let chunk = self
                .policy
                .act(&history, &self.goal, sample_seed(self.seed, step))?;
            self.queue
                .extend(chunk.iter().take(config.execute).map(|a| a.map(f64::from)));
        }
        let command = self
            .queue
            .pop_front()
            .expect("a chunk of at least one action");
        if command.iter().any(|x| !x.is_finite()) {
            let by = "the policy";
            return Err(Error::NonFiniteCommand { by, command }.into());
        }
        Ok(PlanStep {
            command,
            subgoals: 0,
            generation: None,
            elapsed: began.elapsed(),
        })
    }
}

/// The noise seed of a sample drawn at `step` of the episode of `seed`: each its own.
pub(crate) fn sample_seed(seed: u64, step: usize) -> u64 {
    seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ step as u64
}
