//! `MppiPlanner`: MPPI alone (the paper's baseline): the goal as a one-element chain of the
//! goal-set cost, rollouts in MuJoCo, the paper's parameters.

use std::time::Instant;

use subdiff_dynamics::{Model, Observation, PhysicsState, RolloutPool, Rollouts};
use subdiff_mppi::{GoalSetConfig, Mppi, MppiConfig};
use subdiff_sdf::Scene;
use subdiff_tasks::{PlanStep, Planner};

use crate::rollout_cost::GoalSetRollouts;

/// MPPI towards the final goal only.
pub struct MppiPlanner {
    pool: RolloutPool,
    rollouts: Rollouts,
    config: MppiConfig,
    goal_set: GoalSetConfig,
    mppi: Mppi,
    subgoals: Vec<Vec<f64>>,
    scene: Scene,
    previous: [f64; 3],
}

impl MppiPlanner {
    /// A planner simulating `model` on `threads` workers (0: one per core).
    pub fn new(
        model: &Model,
        config: MppiConfig,
        goal_set: GoalSetConfig,
        threads: usize,
    ) -> Result<Self, String> {
        let pool = RolloutPool::new(model, threads).map_err(|e| e.to_string())?;
        let mppi = Mppi::new(config.clone()).map_err(|e| e.to_string())?;
        Ok(Self {
            rollouts: Rollouts::new(config.num_samples, config.horizon, model.num_keypoints()),
            pool,
            config,
            goal_set,
            mppi,
            subgoals: Vec::new(),
            scene: Scene::default(),
            previous: [0.0; 3],
        })
    }
}

impl Planner for MppiPlanner {
    fn name(&self) -> &str {
        "mppi"
    }

    fn reset(&mut self, goal: &[f64], scene: &Scene, seed: u64) -> Result<(), String> {
        let config = MppiConfig {
            seed,
            ..self.config.clone()
        };
        self.mppi = Mppi::new(config).map_err(|e| e.to_string())?;
        self.subgoals = vec![goal.to_vec()];
        self.scene = scene.clone();
        self.previous = [0.0; 3];
        Ok(())
    }

    fn plan(
        &mut self,
        _observation: &Observation,
        state: &PhysicsState,
        _step: usize,
    ) -> Result<PlanStep, String> {
        let began = Instant::now();
        let mut cost = GoalSetRollouts::new(
            &self.pool,
            &mut self.rollouts,
            &self.goal_set,
            &self.subgoals,
            &self.scene,
            self.previous,
        );
        let command = self
            .mppi
            .command(state, &mut cost)
            .map_err(|e| e.to_string())?;
        let u = [command.actions[0], command.actions[1], command.actions[2]];
        self.previous = u;
        Ok(PlanStep {
            command: u,
            subgoals: None,
            elapsed: began.elapsed(),
        })
    }
}
