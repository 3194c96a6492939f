//! RolloutPool: batched equals sequential, thread-count independence, shapes.

use subdiff_dynamics::{DynamicsError, PhysicsState, RolloutPool, Rollouts, Simulator};

use crate::common::{batch_controls, moving_chain};

const SAMPLES: usize = 7;
const HORIZON: usize = 9;

fn run_pool(threads: usize, controls: &[f64]) -> Rollouts {
    let sim = moving_chain(12);
    let pool = RolloutPool::new(sim.model(), threads).unwrap();
    assert_eq!(pool.num_threads(), threads);
    let mut out = Rollouts::new(SAMPLES, HORIZON, sim.model().num_keypoints());
    pool.rollout(&sim.state(), controls, &mut out).unwrap();
    out
}

#[test]
fn batched_rollouts_equal_sequential_simulation() {
    let controls = batch_controls(SAMPLES, HORIZON);
    let out = run_pool(2, &controls);
    let start = moving_chain(12);
    let k = start.model().num_keypoints();
    for i in 0..SAMPLES {
        let mut sim = Simulator::new(start.model()).unwrap();
        sim.restore(&start.state()).unwrap();
        for t in 0..HORIZON {
            let u = &controls[(i * HORIZON + t) * 3..][..3];
            sim.step([u[0], u[1], u[2]]).unwrap();
            let observation = sim.observe();
            assert_eq!(
                out.keypoints_at(i, t),
                observation.stacked_keypoints(),
                "rollout {i} step {t}"
            );
            assert_eq!(
                &out.gripper()[(i * HORIZON + t) * 3..][..3],
                observation.gripper
            );
        }
        assert_eq!(out.keypoints_at(i, HORIZON - 1).len(), k * 3);
    }
    assert!(out.divergence().iter().all(Option::is_none));
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    let controls = batch_controls(SAMPLES, HORIZON);
    let one = run_pool(1, &controls);
    let two = run_pool(2, &controls);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(one.keypoints()), bits(two.keypoints()));
    assert_eq!(bits(one.gripper()), bits(two.gripper()));
    // The rollouts differ from one another, so equality above is not vacuous.
    assert_ne!(
        one.keypoints_at(0, HORIZON - 1),
        one.keypoints_at(1, HORIZON - 1)
    );
}

#[test]
fn reused_buffers_and_pools_give_the_same_result_again() {
    let sim = moving_chain(12);
    let pool = RolloutPool::new(sim.model(), 2).unwrap();
    let controls = batch_controls(SAMPLES, HORIZON);
    let mut out = Rollouts::new(SAMPLES, HORIZON, sim.model().num_keypoints());
    pool.rollout(&sim.state(), &controls, &mut out).unwrap();
    let first = out.clone();
    pool.rollout(&moving_chain(3).state(), &controls, &mut out)
        .unwrap();
    assert_ne!(out.keypoints(), first.keypoints());
    pool.rollout(&sim.state(), &controls, &mut out).unwrap();
    assert_eq!(out.keypoints(), first.keypoints());
}

#[test]
fn controls_of_the_wrong_length_are_an_error() {
    let sim = moving_chain(1);
    let pool = RolloutPool::new(sim.model(), 1).unwrap();
    let mut out = Rollouts::new(2, 3, sim.model().num_keypoints());
    let err = pool
        .rollout(&sim.state(), &[0.0; 17], &mut out)
        .unwrap_err();
    assert!(
        matches!(
            err,
            DynamicsError::Shape {
                name: "controls",
                expected: 18,
                got: 17
            }
        ),
        "{err}"
    );
    let mut wrong_k = Rollouts::new(2, 3, 4);
    assert!(
        pool.rollout(&sim.state(), &[0.0; 18], &mut wrong_k)
            .is_err()
    );
}

#[test]
fn a_state_rebuilt_from_its_values_rolls_out_the_same() {
    let sim = moving_chain(12);
    let rebuilt = PhysicsState::from_values(sim.model(), sim.state().as_slice()).unwrap();
    assert_eq!(rebuilt, sim.state());
    let controls = batch_controls(SAMPLES, HORIZON);
    let pool = RolloutPool::new(sim.model(), 2).unwrap();
    let mut out = Rollouts::new(SAMPLES, HORIZON, sim.model().num_keypoints());
    pool.rollout(&rebuilt, &controls, &mut out).unwrap();
    assert_eq!(out.keypoints(), run_pool(2, &controls).keypoints());
}

#[test]
fn state_values_of_the_wrong_length_or_not_finite_are_refused() {
    let sim = moving_chain(0);
    let values = sim.state().as_slice().to_vec();
    let short = PhysicsState::from_values(sim.model(), &values[1..]);
    assert!(
        matches!(short, Err(DynamicsError::Shape { expected, got, .. }) if got + 1 == expected),
        "{short:?}"
    );
    let mut nan = values.clone();
    nan[3] = f64::NAN;
    let err = PhysicsState::from_values(sim.model(), &nan).unwrap_err();
    assert!(err.to_string().contains("value 3 is NaN"), "{err}");
}
