//! Subgoal redistribution (the paper's 4.1, Fig. 3): before a level is refined, the previous
//! level's subgoals are placed at positions proportional to their cumulative d̂, so that the
//! new level's evenly spaced slots fall densest in the segments that take the MPC longest.
//!
//! For segments d̂₁ … d̂_{M−1}, position j is Σ_{i ≤ j} d̂ᵢ / Σᵢ d̂ᵢ (0 first, 1 last). Without
//! redistribution, positions are even: j / (M − 1).

use subdiff_diffusion::even_positions;

/// The positions in [0, 1] of a chain whose consecutive states are `segments` apart (d̂,
/// non-negative): monotone, 0 first and 1 last. A chain with no length (all d̂ zero, or
/// non-finite) keeps even positions.
pub fn redistributed_positions(segments: &[f64]) -> Vec<f64> {
    let clean: Vec<f64> = segments.iter().map(|d| d.max(0.0)).collect();
    let total: f64 = clean.iter().sum();
    if segments.iter().any(|d| !d.is_finite()) || total <= 0.0 {
        return even_positions(segments.len() + 1);
    }
    let mut positions = Vec::with_capacity(segments.len() + 1);
    let mut sum = 0.0;
    positions.push(0.0);
    for d in &clean {
        sum += d;
        positions.push(sum / total);
    }
    *positions.last_mut().expect("at least one") = 1.0;
    positions
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_follow_the_cumulative_distance() {
        assert_eq!(redistributed_positions(&[1.0, 3.0]), vec![0.0, 0.25, 1.0]);
        assert_eq!(redistributed_positions(&[2.0]), vec![0.0, 1.0]);
        // No length: even.
        assert_eq!(redistributed_positions(&[0.0, 0.0]), vec![0.0, 0.5, 1.0]);
        assert_eq!(
            redistributed_positions(&[f64::NAN, 1.0]),
            vec![0.0, 0.5, 1.0]
        );
    }

    #[test]
    fn positions_are_monotone_from_zero_to_one() {
        let segments = [0.3, 0.0, 7.0, 2.5, -1.0, 0.01, 40.0];
        let p = redistributed_positions(&segments);
        assert_eq!(p.len(), segments.len() + 1);
        assert_eq!((p[0], p[p.len() - 1]), (0.0, 1.0));
        assert!(p.windows(2).all(|w| w[0] <= w[1]), "{p:?}");
    }
}
