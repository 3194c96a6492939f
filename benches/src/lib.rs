//! Shared inputs of the simulator benchmarks, so that each measures the same work as its peer
//! (`peer/rollout.py` builds the same controls).

use std::path::PathBuf;

/// The path of `assets/<relative>`, for example `asset("models/chain.xml")`, the benchmark
/// model (the 10-link chain).
pub fn asset(relative: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets")).join(relative)
}

/// Control sequences `[N,H,3]`: rollout i moves the gripper 1 cm per step along the horizontal
/// direction at angle 2πi/N, rising 2 mm per step.
pub fn fan_controls(samples: usize, horizon: usize) -> Vec<f64> {
    (0..samples)
        .flat_map(|i| {
            let angle = std::f64::consts::TAU * i as f64 / samples as f64;
            (0..horizon).flat_map(move |_| [0.01 * angle.cos(), 0.01 * angle.sin(), 0.002])
        })
        .collect()
}
