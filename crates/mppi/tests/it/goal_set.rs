//! The goal-set cost against a hand computation.

use subdiff_mppi::{ControlBatch, GoalSetConfig, GoalSetCost};

fn subgoals() -> Vec<Vec<f64>> {
    vec![
        vec![0.0, 0.0, 0.0],
        vec![1.0, 0.0, 0.0],
        vec![2.0, 0.0, 0.0],
    ]
}

/// A floor at z = 0: the gripper is in collision below it.
fn floor(p: [f64; 3]) -> f64 {
    p[2]
}

#[test]
fn the_cost_matches_a_hand_computation_on_three_subgoals() {
    // Bonuses λ_remote (1 − γⁱ)/(1 − γ): 0, 0.02, 0.02 · 1.6 = 0.032.
    // t = 0: o = (0.5, 0, 0): 0.25 − 0, 0.25 − 0.02, 2.25 − 0.032 → 0.23;
    //        r = (0, 0, −0.05): 10 · 0.05 = 0.5; u − u₋₁ = (0.01, 0, 0): 0.001 · 1e-4.
    // t = 1: o = (1.9, 0, 0): 3.61, 0.81 − 0.02, 0.01 − 0.032 → −0.022;
    //        r = (0, 0, 0.1): 0; u − u₀ = (0, 0.02, 0): 0.001 · 4e-4.
    let expected = 0.23 + 0.5 + 1e-7 - 0.022 + 4e-7;
    let goals = subgoals();
    let cost = GoalSetCost::new(&GoalSetConfig::default(), &goals, &floor);
    let keypoints = [0.5, 0.0, 0.0, 1.9, 0.0, 0.0];
    let gripper = [0.0, 0.0, -0.05, 0.0, 0.0, 0.1];
    let controls = [0.01, 0.0, 0.0, 0.01, 0.02, 0.0];
    let j = cost.trajectory_cost(&keypoints, &gripper, &controls, &[0.0; 3]);
    assert!((j - expected).abs() < 1e-12, "{j} vs {expected}");

    // The batch form: the same rollout twice, the second diverged (NaN) and so infinite.
    let mut costs = [0.0; 2];
    let batch_controls = [controls, controls].concat();
    let mut batch_keypoints = [keypoints, keypoints].concat();
    batch_keypoints[7] = f64::NAN;
    let batch = ControlBatch::new(&batch_controls, 2, 2, 3).unwrap();
    cost.batch_costs(
        &batch_keypoints,
        &[gripper, gripper].concat(),
        &batch,
        &[0.0; 3],
        &mut costs,
    );
    assert!((costs[0] - expected).abs() < 1e-12);
    assert_eq!(costs[1], f64::INFINITY);
}

#[test]
fn a_later_subgoal_is_preferred_when_two_are_equally_near() {
    let goals = vec![vec![0.0, 0.0, 0.0], vec![2.0, 0.0, 0.0]];
    let cost = GoalSetCost::new(&GoalSetConfig::default(), &goals, &floor);
    // Equidistant (√2 m) from both: the later one wins by its bonus of 0.02.
    let between = [1.0, 0.0, 1.0];
    assert!((cost.state_cost(&between) - (2.0 - 0.02)).abs() < 1e-12);
    // Of two rollouts ending equally near g0 and g2, the one at g2 costs less.
    let near_first = cost.trajectory_cost(&[0.0, 0.1, 0.0], &[0.0, 0.0, 1.0], &[0.0; 3], &[0.0; 3]);
    let near_last = cost.trajectory_cost(&[2.0, 0.1, 0.0], &[0.0, 0.0, 1.0], &[0.0; 3], &[0.0; 3]);
    assert!(near_last < near_first, "{near_last} vs {near_first}");
}

#[test]
fn without_a_discount_the_bonus_grows_linearly() {
    let goals = subgoals();
    let config = GoalSetConfig {
        discount: 1.0,
        ..GoalSetConfig::default()
    };
    let cost = GoalSetCost::new(&config, &goals, &floor);
    assert!((cost.state_cost(&[2.0, 0.0, 0.0]) + 0.04).abs() < 1e-12);
}
