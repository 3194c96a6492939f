//! How good generated subgoals are, measured on held-out dataset trajectories (never on the
//! test pairs): for a truncation [s, e] of a trajectory that training never saw, the chain
//! sampled between its first and last states is compared with the trajectory's own states at
//! the same even positions (the finest level's M states: the truth of where the object went).
//!
//! Per chain, over its inner subgoals: the stacked distance to the true state (cm); the
//! shape error ([`subdiff_tasks::metric::shape_error`], cm: the rope's link lengths, the
//! notebook's cover rigidity); and the largest d̂ between consecutive states (o_cur and o_G
//! included). A collapsed sampler that copies dataset states does not pass: the truth is the
//! held-out trajectory itself, not the nearest dataset state.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use subdiff_dataset::Dataset;
use subdiff_diffusion::even_indices;
use subdiff_mppi::stacked_distance;
use subdiff_tasks::metric::shape_error;

use crate::error::Result;
use crate::generator::SubgoalGenerator;
use crate::reach::largest;

/// A stretch [start, end] of a dataset trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Truncation {
    /// The trajectory's index in the dataset.
    pub trajectory: usize,
    /// Its first state.
    pub start: usize,
    /// Its last state.
    pub end: usize,
}

/// `count` seeded truncations of the trajectories `ids`, each of at least `min_steps` steps.
pub fn truncations(
    dataset: &Dataset,
    ids: &[usize],
    count: usize,
    min_steps: usize,
    seed: u64,
) -> Vec<Truncation> {
    let t_max = dataset.steps();
    let min_steps = min_steps.min(t_max);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    if ids.is_empty() {
        return Vec::new();
    }
    (0..count)
        .map(|_| {
            let trajectory = ids[rng.random_range(0..ids.len())];
            let steps = rng.random_range(min_steps..=t_max);
            let start = rng.random_range(0..=t_max - steps);
            Truncation {
                trajectory,
                start,
                end: start + steps,
            }
        })
        .collect()
}

/// The measures of one chain, or their means over chains.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ChainScores {
    /// Mean stacked distance of the inner subgoals to the true states, cm.
    pub error_cm: f64,
    /// Mean shape error of the inner subgoals, cm.
    pub shape_cm: f64,
    /// The largest d̂ between consecutive states, control steps.
    pub largest_distance: f64,
}

/// A method's row of the quality table.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct QualityRow {
    /// The means over every chain of every truncation.
    pub mean: ChainScores,
    /// The error of the best of the chains sampled per truncation (lowest error), averaged
    /// over truncations, cm.
    pub best_error_cm: f64,
}

/// What [`chain_quality`] needs of the task.
pub struct ShapeReference<'a> {
    /// The object as modelled (K × 3 values).
    pub reference: &'a [f64],
    /// The keypoint pairs whose distance the object fixes.
    pub pairs: &'a [(usize, usize)],
}

/// Scores `chains` chains per truncation sampled by `generator` (seeds `seed`, `seed` + 1,
/// …; a deterministic generator needs one) against the truth of each truncation.
pub fn chain_quality(
    generator: &SubgoalGenerator,
    dataset: &Dataset,
    truncations: &[Truncation],
    chains: usize,
    shape: &ShapeReference,
    seed: u64,
    progress: &mut dyn FnMut(),
) -> Result<QualityRow> {
    let chains = chains.max(1);
    let mut all = Vec::new();
    let mut best = 0.0;
    for (n, t) in truncations.iter().enumerate() {
        let (o_cur, o_goal) = (
            dataset.state(t.trajectory, t.start),
            dataset.state(t.trajectory, t.end),
        );
        // The trajectory's own scene, for a diffuser conditioned on it.
        let scene = generator.scene_context(&dataset.scene(t.trajectory))?;
        let mut errors = Vec::new();
        for c in 0..chains {
            let chain_seed = seed.wrapping_add((n * chains + c) as u64);
            let generated = generator.generate(o_cur, o_goal, scene.as_ref(), chain_seed)?;
            let m = generated.chain.len();
            let truth = even_indices(t.start, t.end, m);
            let inner = 1..m - 1;
            let count = inner.len().max(1) as f64;
            let (mut error, mut shape_total) = (0.0, 0.0);
            for j in inner {
                let state: Vec<f64> = generated.chain[j].iter().map(|&v| f64::from(v)).collect();
                let true_state: Vec<f64> = dataset
                    .state(t.trajectory, truth[j])
                    .iter()
                    .map(|&v| f64::from(v))
                    .collect();
                error += stacked_distance(&state, &true_state);
                shape_total += shape_error(&state, shape.reference, shape.pairs);
            }
            let scores = ChainScores {
                error_cm: 100.0 * error / count,
                shape_cm: 100.0 * shape_total / count,
                largest_distance: largest(&generated.segments),
            };
            errors.push(scores.error_cm);
            all.push(scores);
        }
        best += errors.iter().copied().fold(f64::INFINITY, f64::min);
        progress();
    }
    let n = all.len().max(1) as f64;
    let mean = ChainScores {
        error_cm: all.iter().map(|s| s.error_cm).sum::<f64>() / n,
        shape_cm: all.iter().map(|s| s.shape_cm).sum::<f64>() / n,
        largest_distance: all.iter().map(|s| s.largest_distance).sum::<f64>() / n,
    };
    Ok(QualityRow {
        mean,
        best_error_cm: best / truncations.len().max(1) as f64,
    })
}
