//! Sampling noise: ε ~ N(0, Σ) with Σ diagonal, from a stream seeded per command and
//! iteration, so that the same seed gives the same bits whatever the threads or the history
//! of other generators.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Fills `noise` (`[K,H,du]`) with N(0, diag(sigma)) draws from the stream of
/// (`seed`, `call`, `iteration`).
pub(crate) fn fill(noise: &mut [f64], sigma: &[f64], seed: u64, call: u64, iteration: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(mix(mix(seed, call), iteration));
    let std: Vec<f64> = sigma.iter().map(|s| s.sqrt()).collect();
    for step in noise.chunks_exact_mut(sigma.len()) {
        for (value, std) in step.iter_mut().zip(&std) {
            let z: f64 = StandardNormal.sample(&mut rng);
            *value = std * z;
        }
    }
}

/// SplitMix64 of `a` combined with `b`: distinct, well-mixed seeds for nearby inputs.
fn mix(a: u64, b: u64) -> u64 {
    let mut z = a ^ b
        .wrapping_add(0x9e37_79b9_7f4a_7c15)
        .wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
