//! The table's statistics: per cell Table 1's mean ± std (over pairs of the per-pair mean over
//! seeds), and paired bootstrap 95% intervals (pairs resampled, then seeds within each drawn
//! pair, by the same draws for every method of a test set).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use subdiff_tasks::metric::mean_std;

/// One method's scores on one test set: per pair (in the set's order), per seed, cm.
pub type Grid = Vec<Vec<f64>>;

/// Bootstrap replicates per interval.
pub const REPLICATES: usize = 2000;

/// The stream of the bootstrap's draws (fixed: the table is the same bits on every rebuild).
const SEED: u64 = 0x7ab1e;

/// Table 1's mean ± std of `grid`: over pairs of their mean over seeds.
pub fn cell(grid: &Grid) -> (f64, f64) {
    let per_pair: Vec<f64> = grid.iter().map(|seeds| mean_std(seeds).0).collect();
    mean_std(&per_pair)
}

/// A 95% interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// The 2.5th percentile.
    pub low: f64,
    /// The 97.5th percentile.
    pub high: f64,
}

/// The bootstrap means of several grids over the same pairs, by shared draws: in each
/// replicate, as many pairs as the grids have, drawn with replacement, and for each drawn pair
/// its seeds, drawn with replacement (grids with as many seeds draw the same ones). Returns,
/// per grid, the mean of each replicate.
pub fn replicates(grids: &[&Grid], count: usize) -> Vec<Vec<f64>> {
    let pairs = grids.first().map_or(0, |g| g.len());
    assert!(
        grids.iter().all(|g| g.len() == pairs),
        "paired grids share their pairs"
    );
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut means = vec![Vec::with_capacity(count); grids.len()];
    let mut sums = vec![0.0; grids.len()];
    for _ in 0..count {
        sums.fill(0.0);
        for _ in 0..pairs {
            let pair = rng.random_range(0..pairs);
            // One uniform per seed slot, shared by the grids: the same seed indices wherever
            // the seed counts agree.
            let most = grids.iter().map(|g| g[pair].len()).max().unwrap_or(0);
            let draws: Vec<f64> = (0..most).map(|_| rng.random::<f64>()).collect();
            for (g, grid) in grids.iter().enumerate() {
                let seeds = &grid[pair];
                let n = seeds.len();
                let total: f64 = draws[..n]
                    .iter()
                    .map(|&u| seeds[((u * n as f64) as usize).min(n - 1)])
                    .sum();
                sums[g] += total / n as f64;
            }
        }
        for (g, sum) in sums.iter().enumerate() {
            means[g].push(sum / pairs as f64);
        }
    }
    means
}

/// The 95% percentile interval of `values`.
pub fn interval(values: &[f64]) -> Interval {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let at =
        |q: f64| sorted[((q * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1)];
    Interval {
        low: at(0.025),
        high: at(0.975),
    }
}

/// The interval of the paired difference `a − b` between two grids' replicates.
pub fn difference(a: &[f64], b: &[f64]) -> Interval {
    let diff: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    interval(&diff)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cell_is_table_1s_mean_and_std_over_pairs() {
        let grid = vec![vec![1.0, 3.0], vec![4.0, 4.0]];
        assert_eq!(cell(&grid), (3.0, 1.0));
    }

    #[test]
    fn intervals_hold_the_mean_and_shrink_with_agreement() {
        let spread: Grid = (0..10).map(|p| vec![p as f64, p as f64 + 1.0]).collect();
        let constant: Grid = (0..10).map(|_| vec![5.0, 5.0]).collect();
        let means = replicates(&[&spread, &constant], REPLICATES);
        let wide = interval(&means[0]);
        assert!(wide.low < 5.0 && 5.0 < wide.high && wide.high - wide.low > 1.0);
        // A constant grid's every replicate is its value.
        assert_eq!(
            interval(&means[1]),
            Interval {
                low: 5.0,
                high: 5.0
            }
        );
        // The same draws every time.
        assert_eq!(replicates(&[&spread], 50)[0], replicates(&[&spread], 50)[0]);
    }

    #[test]
    fn pairing_cancels_what_the_pairs_share() {
        // Two methods whose pairs differ widely but whose difference is always 1: unpaired,
        // the intervals overlap; paired, the difference is exactly 1.
        let a: Grid = (0..10).map(|p| vec![10.0 * p as f64 + 1.0]).collect();
        let b: Grid = (0..10).map(|p| vec![10.0 * p as f64]).collect();
        let means = replicates(&[&a, &b], REPLICATES);
        let (ia, ib) = (interval(&means[0]), interval(&means[1]));
        assert!(ia.low < ib.high);
        let d = difference(&means[0], &means[1]);
        assert!(
            (d.low - 1.0).abs() < 1e-9 && (d.high - 1.0).abs() < 1e-9,
            "{d:?}"
        );
    }
}
