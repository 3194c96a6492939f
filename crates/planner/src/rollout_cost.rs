//! `GoalSetRollouts`: MPPI's [`BatchCost`] for the manipulation tasks. Sampled gripper
//! displacements `[K,H,3]` are simulated in MuJoCo by a [`RolloutPool`] from the current
//! [`PhysicsState`] and scored by the paper's [`GoalSetCost`]; a diverged rollout costs +∞.

use subdiff_dynamics::{PhysicsState, RolloutPool, Rollouts};
use subdiff_mppi::{BatchCost, ControlBatch, EvalError, GoalSetConfig, GoalSetCost};
use subdiff_sdf::SignedDistance;

/// Rollouts in MuJoCo scored against the remaining subgoals and a scene's signed distance.
pub struct GoalSetRollouts<'a, D: ?Sized> {
    pool: &'a RolloutPool,
    rollouts: &'a mut Rollouts,
    cost: GoalSetCost<'a, D>,
    previous: [f64; 3],
}

impl<'a, D: SignedDistance + ?Sized> GoalSetRollouts<'a, D> {
    /// Scores rollouts of `pool` (into the caller's `rollouts` buffer, whose N and H are
    /// MPPI's K and H, reused across steps) towards `subgoals` (remaining chain, final goal
    /// last, each K × 3 values) around the solids of `sdf`; `previous` is the last executed
    /// command (u₋₁ of the smoothness term; zero at the start of an episode).
    pub fn new(
        pool: &'a RolloutPool,
        rollouts: &'a mut Rollouts,
        config: &GoalSetConfig,
        subgoals: &'a [Vec<f64>],
        sdf: &'a D,
        previous: [f64; 3],
    ) -> Self {
        Self {
            rollouts,
            pool,
            cost: GoalSetCost::new(config, subgoals, sdf),
            previous,
        }
    }

    /// The rollouts of the last evaluation (keypoints `[K,H,K×3]`, gripper `[K,H,3]`).
    pub fn rollouts(&self) -> &Rollouts {
        self.rollouts
    }
}

impl<D: SignedDistance + ?Sized> BatchCost<PhysicsState> for GoalSetRollouts<'_, D> {
    fn evaluate(
        &mut self,
        start: &PhysicsState,
        controls: &ControlBatch<'_>,
        costs: &mut [f64],
    ) -> Result<(), EvalError> {
        if controls.dim() != 3 {
            return Err(
                format!("gripper controls have 3 dimensions, got {}", controls.dim()).into(),
            );
        }
        self.pool
            .rollout(start, controls.as_slice(), self.rollouts)?;
        let r = &*self.rollouts;
        self.cost
            .batch_costs(r.keypoints(), r.gripper(), controls, &self.previous, costs);
        for (cost, divergence) in costs.iter_mut().zip(r.divergence()) {
            if divergence.is_some() {
                *cost = f64::INFINITY;
            }
        }
        Ok(())
    }
}
