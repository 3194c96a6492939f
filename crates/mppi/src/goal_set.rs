//! The paper's goal-set cost (MPC section): MPPI tracks all remaining subgoals at once,
//! preferring later ones, while the gripper avoids obstacles and the controls stay smooth.
//!
//! For a rollout of H steps with object states oₜ (K keypoints × 3, metres), gripper positions
//! rₜ and controls uₜ:
//!
//! J = Σₜ [ minᵢ ( ‖oₜ − gᵢ‖² − λ_remote (1 − γⁱ)/(1 − γ) ) + λ_col max(−SDF(rₜ), 0)
//!          + λ_smooth ‖uₜ − uₜ₋₁‖² ]
//!
//! with gᵢ the remaining subgoals (i = 0 the next one, the final goal last), ‖·‖² summed over
//! all K × 3 coordinates, and u₋₁ the last executed command.

use serde::{Deserialize, Serialize};
use subdiff_sdf::SignedDistance;

use crate::problem::ControlBatch;

/// Weights of the goal-set cost; the defaults are the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoalSetConfig {
    /// λ_remote, the bonus scale for later subgoals, m² (paper: 0.02). Raising it pulls the
    /// plan further down the chain.
    pub remote_weight: f64,
    /// γ, the discount of the bonus (paper: 0.6): subgoal i earns λ_remote (1 − γⁱ)/(1 − γ).
    pub discount: f64,
    /// λ_col, the weight of the gripper's penetration depth, m per m (paper: 10).
    pub collision_weight: f64,
    /// λ_smooth, the weight of ‖uₜ − uₜ₋₁‖² (paper: 0.001).
    pub smoothness_weight: f64,
}

impl Default for GoalSetConfig {
    fn default() -> Self {
        Self {
            remote_weight: 0.02,
            discount: 0.6,
            collision_weight: 10.0,
            smoothness_weight: 0.001,
        }
    }
}

/// The goal-set cost over a set of subgoals and a scene's signed distance.
pub struct GoalSetCost<'a, D: ?Sized> {
    config: GoalSetConfig,
    subgoals: &'a [Vec<f64>],
    bonus: Vec<f64>,
    sdf: &'a D,
}

impl<'a, D: SignedDistance + ?Sized> GoalSetCost<'a, D> {
    /// The cost towards `subgoals` (the remaining chain, final goal last; each K × 3 values)
    /// avoiding the solids of `sdf` (any `Fn([f64; 3]) -> f64`, or an sdf scene or grid).
    pub fn new(config: &GoalSetConfig, subgoals: &'a [Vec<f64>], sdf: &'a D) -> Self {
        let gamma = config.discount;
        let bonus = (0..subgoals.len())
            .map(|i| {
                let geometric = if (1.0 - gamma).abs() < 1e-12 {
                    i as f64
                } else {
                    (1.0 - gamma.powi(i as i32)) / (1.0 - gamma)
                };
                config.remote_weight * geometric
            })
            .collect();
        Self {
            config: config.clone(),
            subgoals,
            bonus,
            sdf,
        }
    }

    /// minᵢ (‖o − gᵢ‖² − bonusᵢ) for one object state `keypoints` (K × 3).
    pub fn state_cost(&self, keypoints: &[f64]) -> f64 {
        self.subgoals
            .iter()
            .zip(&self.bonus)
            .map(|(goal, bonus)| squared_distance(keypoints, goal) - bonus)
            .fold(f64::INFINITY, f64::min)
    }

    /// J for one rollout: `keypoints` `[H, K×3]`, `gripper` `[H,3]`, `controls` `[H,du]`,
    /// `previous` the last executed command `[du]`.
    pub fn trajectory_cost(
        &self,
        keypoints: &[f64],
        gripper: &[f64],
        controls: &[f64],
        previous: &[f64],
    ) -> f64 {
        let du = previous.len();
        let horizon = gripper.len() / 3;
        let state_len = keypoints.len() / horizon.max(1);
        let mut total = 0.0;
        let mut last = previous;
        for t in 0..horizon {
            let u = &controls[t * du..(t + 1) * du];
            let r = &gripper[t * 3..t * 3 + 3];
            let penetration = (-self.sdf.distance([r[0], r[1], r[2]])).max(0.0);
            total += self.state_cost(&keypoints[t * state_len..(t + 1) * state_len])
                + self.config.collision_weight * penetration
                + self.config.smoothness_weight * squared_distance(u, last);
            last = u;
        }
        total
    }

    /// J for N rollouts into `costs` `[N]`: `keypoints` `[N,H,K×3]`, `gripper` `[N,H,3]`.
    /// A rollout holding a non-finite value (a diverged simulation) costs +∞.
    pub fn batch_costs(
        &self,
        keypoints: &[f64],
        gripper: &[f64],
        controls: &ControlBatch<'_>,
        previous: &[f64],
        costs: &mut [f64],
    ) {
        let n = costs.len();
        let kp_len = keypoints.len() / n.max(1);
        let gr_len = gripper.len() / n.max(1);
        for (k, cost) in costs.iter_mut().enumerate() {
            let kp = &keypoints[k * kp_len..(k + 1) * kp_len];
            let gr = &gripper[k * gr_len..(k + 1) * gr_len];
            let j = self.trajectory_cost(kp, gr, controls.sample(k), previous);
            *cost = if j.is_finite() { j } else { f64::INFINITY };
        }
    }
}

fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}
