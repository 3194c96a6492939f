//! Integration tests of the sdf crate against analytic values.

mod grid;
mod shapes;
mod toml_files;

use rand::{RngExt, SeedableRng};

/// `count` reproducible points uniform in the box [lo, hi]³.
pub fn points(count: usize, lo: f64, hi: f64, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| std::array::from_fn(|_| rng.random_range(lo..hi)))
        .collect()
}

/// A rotation of `angle` radians about the unit `axis`, as a quaternion (w, x, y, z).
pub fn quaternion(axis: [f64; 3], angle: f64) -> [f64; 4] {
    let (s, c) = (angle / 2.0).sin_cos();
    [c, axis[0] * s, axis[1] * s, axis[2] * s]
}
