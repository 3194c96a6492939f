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
//! With a positive `turn_fraction` (0 by default: the paper's policy), that fraction of the
//! draws in step 1 is a turn instead: the gripper swings about the object's joint
//! ([`Task::joint`], the notebook's spine) to one of the joint's limits (a third of the turns
//! each) or to an angle uniform between them (the last third), through targets `turn_step`
//! apart on the arc, the turn ending at the first target the task refuses or that comes within
//! `clearance` of a solid. A uniform target almost never lifts a cover over its spine: of the
//! paper's policy's 10,000 notebook trajectories, 70 close the notebook on the table.
//!
//! Trajectory `id` of a run with seed `s` draws from its own stream (s, id), so a trajectory
//! does not depend on which thread or shard collected it.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use subdiff_dataset::Trajectory;
use subdiff_dynamics::{Observation, Simulator};
use subdiff_mppi::{Mppi, MppiConfig, Stepwise};
use subdiff_sdf::{Scene, SignedDistance};

use crate::error::{Result, TaskError};
use crate::placement::{cross, dot};
use crate::task::Task;

/// Parameters of the random policy.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomPolicyConfig {
    /// T, control steps per trajectory (paper: 100).
    pub steps: usize,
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
    /// The fraction of target draws that are turns about the object's joint (0: none, the
    /// paper's policy; tasks without a joint never turn).
    pub turn_fraction: f64,
    /// The angle between consecutive targets of a turn, radians (20°).
    pub turn_step: f64,
}

impl Default for RandomPolicyConfig {
    fn default() -> Self {
        Self {
            steps: 100,
            max_segment_steps: 20,
            reach_tolerance: 0.01,
            clearance: 0.005,
            collision_weight: 10.0,
            mppi: MppiConfig::default(),
            turn_fraction: 0.0,
            turn_step: 20f64.to_radians(),
        }
    }
}

impl RandomPolicyConfig {
    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        let problem = if !(0.0..=1.0).contains(&self.turn_fraction) {
            format!(
                "turn_fraction must be in [0, 1], got {}",
                self.turn_fraction
            )
        } else if !(self.turn_step.is_finite() && self.turn_step > 0.0) {
            format!("turn_step must be a positive angle, got {}", self.turn_step)
        } else if self.steps == 0 || self.max_segment_steps == 0 {
            "steps and max_segment_steps must be at least 1".into()
        } else {
            return Ok(());
        };
        Err(TaskError::Script {
            name: "random policy".into(),
            problem,
        })
    }

    /// What a dataset records of these settings ([`DatasetMeta::policy`]): the turns, if any;
    /// `None` for the paper's policy.
    ///
    /// [`DatasetMeta::policy`]: subdiff_dataset::DatasetMeta::policy
    pub fn recorded(&self) -> Option<String> {
        (self.turn_fraction > 0.0).then(|| {
            format!(
                "turn_fraction = {}, turn_step = {}",
                self.turn_fraction, self.turn_step
            )
        })
    }
}

/// Collects trajectory `id` of the run with seed `seed`.
pub fn collect_trajectory(
    task: &dyn Task,
    config: &RandomPolicyConfig,
    seed: u64,
    id: u64,
) -> Result<Trajectory> {
    config.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(id);
    let episode_seed: u64 = rng.random();
    let (start, scene) = task.reset(episode_seed)?;
    let mut sim = Simulator::new(task.model())?;
    sim.restore(&start)?;
    let observation = sim.observe();
    let mut keypoints = observation.stacked_keypoints();
    let mut gripper = observation.gripper.to_vec();
    let mut actions = Vec::with_capacity(config.steps * 3);
    let mppi_config = MppiConfig {
        seed: rng.random(),
        ..config.mppi.clone()
    };
    let mut mppi = Mppi::new(mppi_config).map_err(|e| policy_error(id, e.to_string()))?;
    let control = task.model().control().clone();
    let mut steps = 0;
    let mut targets = Vec::new();
    while steps < config.steps {
        if targets.is_empty() {
            let observation = sim.observe();
            targets = turn(task, &scene, config, &observation, &mut rng).unwrap_or_default();
            if targets.is_empty() {
                targets.push(
                    sample_target(task, &scene, config, &mut rng).ok_or_else(|| {
                        policy_error(id, "no acceptable target in 10,000 draws".into())
                    })?,
                );
            }
            targets.reverse();
        }
        let target = targets.pop().expect("a target");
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
            if distance(at, target) <= config.reach_tolerance || steps == config.steps {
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

/// With probability `turn_fraction`, the targets of a turn about the task's joint from the
/// gripper's place (in order; empty if the first is refused); `None` otherwise. Draws nothing
/// when `turn_fraction` is 0.
fn turn(
    task: &dyn Task,
    scene: &Scene,
    config: &RandomPolicyConfig,
    observation: &Observation,
    rng: &mut ChaCha8Rng,
) -> Option<Vec<[f64; 3]>> {
    if !(config.turn_fraction > 0.0 && rng.random_bool(config.turn_fraction)) {
        return None;
    }
    let joint = task.joint(&observation.stacked_keypoints())?;
    let [low, high] = joint.limits;
    let angle = match rng.random_range(0..3) {
        0 => low,
        1 => high,
        _ => rng.random_range(low..=high),
    };
    let (centre, axis) = (joint.centre, joint.axis);
    let count = (angle.abs() / config.turn_step).ceil().max(1.0) as usize;
    let arm: [f64; 3] = std::array::from_fn(|c| observation.gripper[c] - centre[c]);
    Some(
        (1..=count)
            .map(|i| {
                let turned = rotated(arm, axis, angle * i as f64 / count as f64);
                std::array::from_fn(|c| centre[c] + turned[c])
            })
            .take_while(|&p| task.accepts_target(p) && scene.distance(p) >= config.clearance)
            .collect(),
    )
}

/// `v` turned by `angle` about the unit `axis` (Rodrigues' formula).
fn rotated(v: [f64; 3], axis: [f64; 3], angle: f64) -> [f64; 3] {
    let (sin, cos) = angle.sin_cos();
    let (cross, dot) = (cross(axis, v), dot(axis, v));
    std::array::from_fn(|c| v[c] * cos + cross[c] * sin + axis[c] * dot * (1.0 - cos))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::NotebookTask;

    #[test]
    fn a_turn_swings_the_gripper_about_the_spine_in_even_steps() {
        let task = NotebookTask::new().unwrap();
        let (start, scene) = task.reset(3).unwrap();
        let mut sim = Simulator::new(task.model()).unwrap();
        sim.restore(&start).unwrap();
        let observation = sim.observe();
        let config = RandomPolicyConfig {
            turn_fraction: 1.0,
            ..RandomPolicyConfig::default()
        };
        let joint = task.joint(&observation.stacked_keypoints()).unwrap();
        let (centre, axis) = (joint.centre, joint.axis);
        assert!(joint.limits[0] <= joint.limits[1]);
        assert!((joint.limits[1] - joint.limits[0] - std::f64::consts::PI).abs() < 1e-9);
        // Distance from the spine's line, and the component along it.
        let from_axis = |p: [f64; 3]| {
            let v: [f64; 3] = std::array::from_fn(|c| p[c] - centre[c]);
            let along: f64 = (0..3).map(|c| v[c] * axis[c]).sum();
            let across = (0..3)
                .map(|c| (v[c] - along * axis[c]).powi(2))
                .sum::<f64>()
                .sqrt();
            (across, along)
        };
        let arm = from_axis(observation.gripper);
        // The signed angle of a point about the axis from the gripper's place.
        let start: [f64; 3] = std::array::from_fn(|c| observation.gripper[c] - centre[c]);
        let turned_by = |p: [f64; 3]| {
            let v: [f64; 3] = std::array::from_fn(|c| p[c] - centre[c]);
            dot(axis, cross(start, v)).atan2(dot(start, v))
        };
        let mut turns = 0;
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let targets = turn(&task, &scene, &config, &observation, &mut rng).unwrap();
            let mut previous = observation.gripper;
            for &target in &targets {
                let (across, along) = from_axis(target);
                assert!((across - arm.0).abs() < 1e-9 && (along - arm.1).abs() < 1e-9);
                // A chord of at most turn_step on the arc.
                let chord = distance(previous, target);
                assert!(chord <= 2.0 * arm.0 * (config.turn_step / 2.0).sin() + 1e-9);
                assert!(scene.distance(target) >= config.clearance);
                let angle = turned_by(target);
                assert!(joint.limits[0] - 1e-9 <= angle && angle <= joint.limits[1] + 1e-9);
                previous = target;
            }
            turns += usize::from(!targets.is_empty());
        }
        assert!(turns > 0, "no turn left the surface in 20 draws");
        // Without turns the policy draws nothing for them.
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let before = rng.clone().random::<u64>();
        let paper = RandomPolicyConfig::default();
        assert_eq!(turn(&task, &scene, &paper, &observation, &mut rng), None);
        assert_eq!(rng.random::<u64>(), before);
    }

    #[test]
    fn rotation_keeps_length_and_the_axis_component() {
        let v = [0.3, -0.2, 0.5];
        let axis = [0.0, 0.6, 0.8];
        for angle in [0.0, 0.7, -2.0, std::f64::consts::PI] {
            let r = rotated(v, axis, angle);
            let norm = |x: [f64; 3]| x.iter().map(|a| a * a).sum::<f64>().sqrt();
            let dot = |x: [f64; 3]| (0..3).map(|c| x[c] * axis[c]).sum::<f64>();
            assert!((norm(r) - norm(v)).abs() < 1e-12 && (dot(r) - dot(v)).abs() < 1e-12);
        }
        let quarter = rotated(
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            std::f64::consts::FRAC_PI_2,
        );
        assert!(distance(quarter, [0.0, 1.0, 0.0]) < 1e-12);
    }
}
