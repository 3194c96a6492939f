//! `ChainTracker`: MPPI with the goal-set cost over a subgoal chain (the paper's 4.3), shared
//! by every method that follows subgoals. Before each command the reached subgoals leave the
//! chain ([`SubgoalChain`] and its [`ReachRule`]); the final goal never does. MPPI alone is
//! this tracker with the goal as a one-element chain.

use subdiff_dynamics::{Model, PhysicsState, RolloutPool, Rollouts};
use subdiff_mppi::{GoalSetConfig, Mppi, MppiConfig, ReachRule, SubgoalChain};
use subdiff_sdf::Scene;

use crate::error::{Error, Result};
use crate::rollout_cost::GoalSetRollouts;

/// MPPI tracking the remaining subgoals of a chain.
pub struct ChainTracker {
    pool: RolloutPool,
    rollouts: Rollouts,
    config: MppiConfig,
    goal_set: GoalSetConfig,
    reach: ReachRule,
    mppi: Mppi,
    chain: SubgoalChain,
    scene: Scene,
    previous: [f64; 3],
}

impl ChainTracker {
    /// A tracker simulating `model` on `threads` workers (0: one per core); `reach` decides
    /// when a subgoal is reached.
    pub fn new(
        model: &Model,
        config: MppiConfig,
        goal_set: GoalSetConfig,
        reach: ReachRule,
        threads: usize,
    ) -> Result<Self> {
        if config.control_dim() != 3 {
            return Err(Error::Config(format!(
                "mppi: the gripper has 3 control dimensions, the config {}",
                config.control_dim()
            )));
        }
        let pool = RolloutPool::new(model, threads)?;
        let mppi = Mppi::new(config.clone())?;
        let goal = vec![0.0; model.num_keypoints() * 3];
        Ok(Self {
            rollouts: Rollouts::new(config.num_samples, config.horizon, model.num_keypoints()),
            chain: SubgoalChain::new(vec![goal], reach.clone())?,
            pool,
            config,
            goal_set,
            reach,
            mppi,
            scene: Scene::default(),
            previous: [0.0; 3],
        })
    }

    /// H, MPPI's horizon in control steps.
    pub fn horizon(&self) -> usize {
        self.config.horizon
    }

    /// A new episode towards `goal` in `scene`: a fresh MPPI seeded by `seed`, the chain the
    /// goal alone.
    pub fn reset(&mut self, goal: &[f64], scene: &Scene, seed: u64) -> Result<()> {
        self.mppi = Mppi::new(MppiConfig {
            seed,
            ..self.config.clone()
        })?;
        self.chain = SubgoalChain::new(vec![goal.to_vec()], self.reach.clone())?;
        self.scene = scene.clone();
        self.previous = [0.0; 3];
        Ok(())
    }

    /// Follows `subgoals` from now on (the final goal last), replacing the chain.
    pub fn follow(&mut self, subgoals: Vec<Vec<f64>>) -> Result<()> {
        self.chain = SubgoalChain::new(subgoals, self.reach.clone())?;
        Ok(())
    }

    /// The remaining subgoals, the final goal last.
    pub fn remaining(&self) -> &[Vec<f64>] {
        self.chain.remaining()
    }

    /// Drops the subgoals `observed` (K × 3 values) has reached, then plans from `state` and
    /// returns the command.
    pub fn command(&mut self, observed: &[f64], state: &PhysicsState) -> Result<[f64; 3]> {
        self.chain.update(observed);
        let mut cost = GoalSetRollouts::new(
            &self.pool,
            &mut self.rollouts,
            &self.goal_set,
            self.chain.remaining(),
            &self.scene,
            self.previous,
        );
        let command = self.mppi.command(state, &mut cost)?;
        let u = [command.actions[0], command.actions[1], command.actions[2]];
        if !u.iter().all(|x| x.is_finite()) {
            return Err(Error::NonFiniteCommand {
                by: "MPPI",
                command: u,
            });
        }
        self.previous = u;
        Ok(u)
    }
}
