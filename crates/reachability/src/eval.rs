//! Evaluation on held-out trajectories (the targets).
//!
//! For pairs under `bins` steps apart on held-out trajectories: the mean absolute error of d̂
//! against the steps apart, beside that of the best constant predictor (the median); and the
//! precision and recall of the decision d̂ < H against "fewer than H steps apart". And, for
//! what the level loop also asks, far pairs (at least `bins` steps apart on a trajectory, or
//! from two trajectories): how often d̂ calls them reachable.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use subdiff_dataset::Dataset;

use crate::error::{ReachabilityError, Result};
use crate::model::ReachabilityModel;
use crate::pairs::{evaluation_pairs, far_pairs, split};

/// The evaluation's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Pairs evaluated.
    pub pairs: usize,
    /// MAE of d̂ against the steps apart, steps.
    pub mae: f64,
    /// MAE of the best constant predictor (the median steps apart), steps.
    pub constant_mae: f64,
    /// Precision of d̂ < H.
    pub precision: f64,
    /// Recall of d̂ < H.
    pub recall: f64,
    /// Far pairs evaluated (at least `bins` steps apart, or from two trajectories).
    pub far_pairs: usize,
    /// The fraction of far pairs with d̂ < H (NaN without far pairs).
    pub far_reachable: f64,
    /// The mean d̂ of far pairs, steps (NaN without far pairs).
    pub far_mean: f64,
}

impl Evaluation {
    /// 1 − MAE / constant MAE: how much better than a constant (target ≥ 0.3).
    pub fn improvement(&self) -> f64 {
        1.0 - self.mae / self.constant_mae
    }
}

/// Evaluates `model` on `count` pairs of the held-out trajectories of `dataset`, and on up to
/// `count` far pairs of them; `horizon` is H, the threshold of the decision d̂ < H (the
/// planner config's MPC horizon).
pub fn evaluate(
    model: &ReachabilityModel,
    dataset: &Dataset,
    count: usize,
    horizon: f64,
    seed: u64,
) -> Result<Evaluation> {
    if !(horizon.is_finite() && horizon > 0.0) {
        return Err(ReachabilityError::Config(format!(
            "H must be positive, got {horizon}"
        )));
    }
    let config = model.config();
    let ids = split(dataset, config.holdout_every, true);
    if ids.is_empty() || dataset.steps() < 1 {
        return Err(ReachabilityError::Mismatch(format!(
            "the dataset has {} trajectories of {} steps: evaluation needs at least 2 (one \
             held out) of at least 1 step",
            dataset.len(),
            dataset.steps()
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let batch = evaluation_pairs(dataset, &ids, count, config.bins, &mut rng);
    let predicted = model.distance(&batch.a, &batch.b)?;
    let truth: Vec<f64> = batch.labels.iter().map(|&g| f64::from(g)).collect();
    let mae = predicted
        .iter()
        .zip(&truth)
        .map(|(p, t)| (f64::from(*p) - t).abs())
        .sum::<f64>()
        / truth.len() as f64;
    let mut sorted = truth.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let constant_mae = truth.iter().map(|t| (t - median).abs()).sum::<f64>() / truth.len() as f64;
    let (mut tp, mut fp, mut fn_) = (0usize, 0usize, 0usize);
    for (p, t) in predicted.iter().zip(&truth) {
        match (f64::from(*p) < horizon, *t < horizon) {
            (true, true) => tp += 1,
            (true, false) => fp += 1,
            (false, true) => fn_ += 1,
            (false, false) => {}
        }
    }
    let far = far_pairs(dataset, &ids, count, config.bins, &mut rng);
    let far_distances: Vec<f64> = if far.labels.is_empty() {
        Vec::new()
    } else {
        let distances = model.distance(&far.a, &far.b)?;
        distances.into_iter().map(f64::from).collect()
    };
    let far_count = far_distances.len() as f64;
    let reachable = far_distances.iter().filter(|&&d| d < horizon).count();
    Ok(Evaluation {
        pairs: truth.len(),
        mae,
        constant_mae,
        precision: tp as f64 / (tp + fp).max(1) as f64,
        recall: tp as f64 / (tp + fn_).max(1) as f64,
        far_pairs: far_distances.len(),
        far_reachable: reachable as f64 / far_count,
        far_mean: far_distances.iter().sum::<f64>() / far_count,
    })
}
