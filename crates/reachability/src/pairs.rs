//! Training and evaluation pairs from the offline dataset.
//!
//! A training pair takes a trajectory, a state t, and a state t + g of its future with the
//! gap g uniform in 1…min(max_gap, T − t); its label is the bin of g (g − 1, clipped to the
//! last bin). With `negative_fraction` > 0, that fraction of pairs takes instead a random
//! state of another trajectory, labelled with the last bin.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use subdiff_dataset::Dataset;

/// A batch of pairs: states `[N, D]` flattened, and labels `[N]`.
#[derive(Default)]
pub struct PairBatch {
    /// The first states.
    pub a: Vec<f32>,
    /// The second states.
    pub b: Vec<f32>,
    /// The bins (training) or the steps apart (evaluation).
    pub labels: Vec<u32>,
}

/// The trajectory indices used for training (all but every `holdout_every`-th) or for
/// evaluation (those). A dataset of fewer than `holdout_every` trajectories (but at least two)
/// holds out its last one, so that there is always something to evaluate on.
pub fn split(dataset: &Dataset, holdout_every: usize, held_out: bool) -> Vec<usize> {
    let n = dataset.len();
    let is_held_out = |i: usize| {
        if n < holdout_every {
            n >= 2 && i == n - 1
        } else {
            i % holdout_every == holdout_every - 1
        }
    };
    (0..n).filter(|&i| is_held_out(i) == held_out).collect()
}

/// Samples `count` training pairs from the trajectories `ids`.
pub fn training_pairs(
    dataset: &Dataset,
    ids: &[usize],
    count: usize,
    bins: usize,
    max_gap: usize,
    negative_fraction: f64,
    rng: &mut ChaCha8Rng,
) -> PairBatch {
    let t_max = dataset.steps();
    let mut batch = PairBatch::default();
    for _ in 0..count {
        let i = ids[rng.random_range(0..ids.len())];
        let t = rng.random_range(0..t_max);
        batch.a.extend_from_slice(dataset.state(i, t));
        if ids.len() > 1 && rng.random_bool(negative_fraction) {
            let other = another(ids, i, rng);
            batch
                .b
                .extend_from_slice(dataset.state(other, rng.random_range(0..=t_max)));
            batch.labels.push(bins as u32 - 1);
        } else {
            let gap = rng.random_range(1..=max_gap.min(t_max - t));
            batch.b.extend_from_slice(dataset.state(i, t + gap));
            batch.labels.push((gap.min(bins) - 1) as u32);
        }
    }
    batch
}

/// Samples `count` evaluation pairs under `bins` steps apart from the trajectories `ids`;
/// the labels are the steps apart.
pub fn evaluation_pairs(
    dataset: &Dataset,
    ids: &[usize],
    count: usize,
    bins: usize,
    rng: &mut ChaCha8Rng,
) -> PairBatch {
    let t_max = dataset.steps();
    let mut batch = PairBatch::default();
    for _ in 0..count {
        let i = ids[rng.random_range(0..ids.len())];
        let gap = rng.random_range(1..bins.min(t_max + 1));
        let t = rng.random_range(0..=t_max - gap);
        batch.a.extend_from_slice(dataset.state(i, t));
        batch.b.extend_from_slice(dataset.state(i, t + gap));
        batch.labels.push(gap as u32);
    }
    batch
}

/// Samples up to `count` far pairs from the trajectories `ids`, labelled `bins` (at least that
/// many steps apart, or unrelated): alternately a state and one at least `bins` steps later on
/// its trajectory (when trajectories are that long) and a state and one of another trajectory
/// (when there are two). Fewer when neither kind exists.
pub fn far_pairs(
    dataset: &Dataset,
    ids: &[usize],
    count: usize,
    bins: usize,
    rng: &mut ChaCha8Rng,
) -> PairBatch {
    let t_max = dataset.steps();
    let (later, across) = (t_max >= bins, ids.len() > 1);
    let mut batch = PairBatch::default();
    for n in 0..count {
        let i = ids[rng.random_range(0..ids.len())];
        let (j, t, u) = if later && (n % 2 == 0 || !across) {
            let t = rng.random_range(0..=t_max - bins);
            (i, t, rng.random_range(t + bins..=t_max))
        } else if across {
            (
                another(ids, i, rng),
                rng.random_range(0..=t_max),
                rng.random_range(0..=t_max),
            )
        } else {
            break;
        };
        batch.a.extend_from_slice(dataset.state(i, t));
        batch.b.extend_from_slice(dataset.state(j, u));
        batch.labels.push(bins as u32);
    }
    batch
}

/// A trajectory of `ids` other than `i` (`ids` holds at least two).
fn another(ids: &[usize], i: usize, rng: &mut ChaCha8Rng) -> usize {
    loop {
        let j = ids[rng.random_range(0..ids.len())];
        if j != i {
            break j;
        }
    }
}
