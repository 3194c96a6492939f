//! Simulator::fit_keypoints: a state's keypoints, fitted from elsewhere, come back.

use subdiff_dynamics::{DynamicsError, Simulator};

use crate::common::{chain, moving_chain};

fn max_distance(a: &[f64], b: &[f64]) -> f64 {
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max)
}

#[test]
fn keypoints_fitted_from_the_straight_chain_match_a_moved_chain_within_a_micrometre() {
    let moved = moving_chain(150);
    let observed = moved.observe();
    let mut sim = Simulator::new(&chain()).unwrap();
    let before = max_distance(
        &sim.observe().stacked_keypoints(),
        &observed.stacked_keypoints(),
    );
    let fit = sim
        .fit_keypoints(&observed.stacked_keypoints(), observed.gripper)
        .unwrap();
    let after = max_distance(
        &sim.observe().stacked_keypoints(),
        &observed.stacked_keypoints(),
    );
    assert!(before > 0.05, "the chain moved {before} m");
    assert!(after < 1e-6 && fit.rms < 1e-6, "{after} m left, {fit:?}");
    assert_eq!(sim.observe().gripper, observed.gripper);
    assert!(sim.raw().qvel().iter().all(|v| *v == 0.0));
}

#[test]
fn keypoints_of_the_wrong_length_or_not_finite_are_refused() {
    let mut sim = Simulator::new(&chain()).unwrap();
    let keypoints = sim.observe().stacked_keypoints();
    let short = sim.fit_keypoints(&keypoints[1..], [0.0; 3]);
    assert!(
        matches!(short, Err(DynamicsError::Shape { .. })),
        "{short:?}"
    );
    let mut nan = keypoints.clone();
    nan[0] = f64::NAN;
    assert!(sim.fit_keypoints(&nan, [0.0; 3]).is_err());
}
