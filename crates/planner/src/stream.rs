//! The seeds of independent random streams drawn from one seed.

/// Stream `k` of `seed`: streams a golden-ratio stride apart, so that each regeneration and
/// each level draws its own.
pub(crate) fn stream(seed: u64, k: u64) -> u64 {
    seed ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15)
}
