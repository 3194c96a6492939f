//! The random policy that collects the offline dataset (the paper's Implementation section).
//!
//! For each trajectory, repeatedly:
//! 1. sample a target uniformly in the task's workspace box, rejecting points the task refuses
//!    ([`Task::accepts_target`]) and points within `clearance` of the scene's solids;
//! 2. plan a collision-free gripper path to it with MPPI (the paper's parameters) over the
//!    gripper's kinematics p' = p + clamp(u) and the scene's SDF: the planner's rollouts do not
//!    simulate the object, so this is cheap;
//! 3. execute the plan in MuJoCo, recording, until the gripper is within `reach_tolerance` of
//!    the target or `max_segment_steps` have passed.
//!
//! Trajectory `id` of a run with seed `s` draws from its own stream (s, id), so a trajectory
//! does not depend on which thread or shard collected it.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use subdiff_dataset::Trajectory;
use subdiff_dynamics::Simulator;
use subdiff_mppi::{Mppi, MppiConfig, Stepwise};
use subdiff_sdf::{Scene, SignedDistance};

use crate::error::{Result, TaskError};
use crate::task::Task;

/// Parameters of the random policy.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomPolicyConfig {
    /// T, control steps per trajectory (paper: 100).
    pub horizon: usize,
    /// Steps spent on one target at most (20).
    pub max_segment_steps: usize,
    /// A target is reached within this distance, metres (0.01).
    pub reach_tolerance: f64,
    /// Targets keep at least this distance from every solid, the table included, metres
    /// (0.005).
    pub clearance: f64,
    /// Weight of the gripper's penetration in the path planner's cost (10, as λ_col).
    pub collision_weight: f64,
    /// The path planner (the paper's MPPI parameters).
    pub mppi: MppiConfig,
}

impl Default for RandomPolicyConfig {
    fn default() -> Self {
        Self {
            horizon: 100,
            max_segment_steps: 20,
            reach_tolerance: 0.01,
            clearance: 0.005,
            collision_weight: 10.0,
            mppi: MppiConfig::default(),
        }
    }
}

/// Collects trajectory `id` of the run with seed `seed`.
pub fn collect_trajectory(
    task: &dyn Task,
    config: &RandomPolicyConfig,
    seed: u64,
    id: u64,
) -> Result<Trajectory> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(id);
    let episode_seed: u64 = rng.random();
    let (start, scene) = task.reset(episode_seed)?;
    let mut sim = Simulator::new(task.model())?;
    sim.restore(&start)?;
    let observation = sim.observe();
    let mut keypoints = observation.stacked_keypoints();
    let mut gripper = observation.gripper.to_vec();
    let mut actions = Vec::with_capacity(config.horizon * 3);
    let mppi_config = MppiConfig {
        seed: rng.random(),
        ..config.mppi.clone()
    };
    let mut mppi = Mppi::new(mppi_config).map_err(|e| policy_error(id, e.to_string()))?;
    let control = task.model().control().clone();
    let mut steps = 0;
    while steps < config.horizon {
        let target = sample_target(task, &scene, config, &mut rng)
            .ok_or_else(|| policy_error(id, "no acceptable target in 10,000 draws".into()))?;
        let mut problem = Stepwise {
            dynamics: |p: &[f64; 3], u: &[f64]| {
                let u = control.clamp([u[0], u[1], u[2]]);
                [p[0] + u[0], p[1] + u[1], p[2] + u[2]]
            },
            running_cost: |p: &[f64; 3], _: &[f64]| {
                let d2: f64 = (0..3).map(|c| (p[c] - target[c]).powi(2)).sum();
                d2 + config.collision_weight * (-scene.distance(*p)).max(0.0)
            },
            terminal_cost: |_: &[f64; 3]| 0.0,
        };
        mppi.reset();
        for _ in 0..config.max_segment_steps {
            let at = sim.observe().gripper;
            if distance(at, target) <= config.reach_tolerance || steps == config.horizon {
                break;
            }
            let command = mppi
                .command(&at, &mut problem)
                .map_err(|e| policy_error(id, e.to_string()))?;
            let applied = sim.step([command.actions[0], command.actions[1], command.actions[2]])?;
            let observation = sim.observe();
            keypoints.extend(observation.stacked_keypoints());
            gripper.extend(observation.gripper);
            actions.extend(applied);
            steps += 1;
        }
    }
    Ok(Trajectory {
        id,
        keypoints,
        gripper,
        actions,
        // The whole scene, planes included: what the planner sees in the same episode.
        obstacles: scene.shapes().to_vec(),
    })
}

/// A uniform target in the workspace that the task accepts and that keeps clear of solids.
fn sample_target(
    task: &dyn Task,
    scene: &Scene,
    config: &RandomPolicyConfig,
    rng: &mut ChaCha8Rng,
) -> Option<[f64; 3]> {
    let workspace = task.workspace();
    (0..10_000).find_map(|_| {
        let p: [f64; 3] =
            std::array::from_fn(|c| rng.random_range(workspace.min[c]..=workspace.max[c]));
        (task.accepts_target(p) && scene.distance(p) >= config.clearance).then_some(p)
    })
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>().sqrt()
}

fn policy_error(id: u64, problem: String) -> TaskError {
    TaskError::Script {
        name: format!("random policy, trajectory {id}"),
        problem,
    }
}
