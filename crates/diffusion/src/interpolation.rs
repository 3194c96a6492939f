//! Interpolation matrices between chains of different lengths, from fractional positions.
//!
//! A chain of M states sits at positions in [0, 1] (evenly spaced: i/(M − 1); a single state
//! at 1/2). Resampling it at other positions is linear interpolation between the two nearest
//! states, a matrix R `[N, M]` applied along the chain axis. Matrices, rather than candle's
//! `interpolate1d` (whose backward only handles integer factors) or `conv_transpose1d` (which
//! has none), carry gradients for any pair of lengths (5 → 7, 9 → 5, …). At inference the
//! source positions move with reachability (the paper's redistribution).

/// Evenly spaced positions of a chain of `m` states.
pub fn even_positions(m: usize) -> Vec<f64> {
    match m {
        0 => Vec::new(),
        1 => vec![0.5],
        _ => (0..m).map(|i| i as f64 / (m - 1) as f64).collect(),
    }
}

/// R `[to.len(), from.len()]`, row-major: row j interpolates the states at `from` (ascending)
/// at position `to[j]`, clamped to the first and last state.
pub fn interpolation_matrix(from: &[f64], to: &[f64]) -> Vec<f32> {
    let m = from.len();
    let mut matrix = vec![0.0f32; to.len() * m];
    for (j, &p) in to.iter().enumerate() {
        let row = &mut matrix[j * m..(j + 1) * m];
        if m == 1 || p <= from[0] {
            row[0] = 1.0;
            continue;
        }
        if p >= from[m - 1] {
            row[m - 1] = 1.0;
            continue;
        }
        let i = from
            .windows(2)
            .position(|w| p <= w[1])
            .expect("p lies inside the positions");
        let span = from[i + 1] - from[i];
        let t = if span > 0.0 {
            (p - from[i]) / span
        } else {
            0.0
        };
        row[i] = (1.0 - t) as f32;
        row[i + 1] = t as f32;
    }
    matrix
}
