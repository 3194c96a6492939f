//! Training samples from the offline dataset (the paper's Implementation section). Each
//! sample: a trajectory, a truncation of it (start s, end e), a level l ≥ 1 of the
//! hierarchy; the target is M_l evenly spaced states of the truncation (rounded indices, both
//! ends included), the conditioning M_{l−1} evenly spaced states of the same truncation plus
//! Gaussian noise. A batch shares one level, so that its chains have one length.

use candle_core::Tensor;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use subdiff_dataset::Dataset;

use crate::error::{DiffusionError, Result};
use crate::model::SubgoalDiffuser;
use crate::process::gaussian;

/// A batch of one level: normalised chains `[B, D, M_l]` and noisy previous levels
/// `[B, D, M_{l−1}]`.
pub struct LevelBatch {
    /// The level l (index into the hierarchy).
    pub level: usize,
    /// The targets.
    pub target: Tensor,
    /// The conditioning.
    pub previous: Tensor,
    /// The dataset trajectory of each chain.
    pub trajectories: Vec<usize>,
    /// The time step of each chain's first state (its o_cur) in its trajectory.
    pub starts: Vec<usize>,
}

/// The indices of `m` evenly spaced states from `start` to `end`, rounded.
pub fn even_indices(start: usize, end: usize, m: usize) -> Vec<usize> {
    (0..m)
        .map(|j| start + ((j * (end - start)) as f64 / (m - 1) as f64).round() as usize)
        .collect()
}

/// Samples a batch of `size` chains of one random level from the trajectories `ids`.
pub fn level_batch(
    model: &SubgoalDiffuser,
    dataset: &Dataset,
    ids: &[usize],
    size: usize,
    rng: &mut ChaCha8Rng,
) -> Result<LevelBatch> {
    let hierarchy = &model.config().hierarchy;
    let level = rng.random_range(1..hierarchy.len());
    let (m, m_prev) = (hierarchy[level], hierarchy[level - 1]);
    let t_max = dataset.steps();
    if t_max + 1 < m || ids.is_empty() {
        return Err(DiffusionError::Shape(format!(
            "trajectories of {t_max} steps cannot hold chains of {m} states"
        )));
    }
    let d = dataset.num_keypoints() * 3;
    let (mut target, mut previous) = (
        Vec::with_capacity(size * m * d),
        Vec::with_capacity(size * m_prev * d),
    );
    let mut trajectories = Vec::with_capacity(size);
    let mut starts = Vec::with_capacity(size);
    for _ in 0..size {
        let i = ids[rng.random_range(0..ids.len())];
        trajectories.push(i);
        let start = rng.random_range(0..=t_max + 1 - m);
        let end = rng.random_range(start + m - 1..=t_max);
        starts.push(start);
        for t in even_indices(start, end, m) {
            target.extend_from_slice(dataset.state(i, t));
        }
        for t in even_indices(start, end, m_prev) {
            previous.extend_from_slice(dataset.state(i, t));
        }
    }
    let device = model.unet().params().device();
    let as_chains = |values: Vec<f32>, m: usize| -> Result<Tensor> {
        let t = Tensor::from_vec(values, (size, m, d), device)?;
        Ok(model
            .normalizer()
            .normalize(&t)?
            .transpose(1, 2)?
            .contiguous()?)
    };
    let target = as_chains(target, m)?;
    let previous = as_chains(previous, m_prev)?;
    let noise = (gaussian(previous.dims(), rng, device)? * model.config().condition_noise)?;
    Ok(LevelBatch {
        level,
        target,
        previous: (previous + noise)?,
        trajectories,
        starts,
    })
}
