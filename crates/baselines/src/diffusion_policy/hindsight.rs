//! Training samples with hindsight goals: a trajectory of the dataset and a step t, uniform
//! in 0 … T − H; the observations at t − n + 1 … t (the first one repeated before the
//! trajectory's start); the actions a_t … a_{t+H−1}; and as the goal, the keypoints at a
//! later step of the same trajectory, uniform in t + 1 … T (the relabelling of Andrychowicz
//! et al., 2017: whatever the random policy reached is a goal it reached).

use candle_core::{Device, Tensor};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use subdiff_dataset::Dataset;

use crate::error::{BaselineError, Result};

/// A batch of B samples, in metres.
pub struct HindsightBatch {
    /// The observed keypoints, oldest first, `[B, n, D]`.
    pub keypoints: Tensor,
    /// The observed gripper positions, `[B, n, 3]`.
    pub gripper: Tensor,
    /// The goals' keypoints, `[B, D]`.
    pub goal: Tensor,
    /// The actions, `[B, H, 3]`.
    pub actions: Tensor,
    /// Each sample's trajectory.
    pub trajectories: Vec<usize>,
    /// Each sample's step t.
    pub steps: Vec<usize>,
}

/// Draws `size` samples of `chunk_length` actions and `observations` observations from the
/// trajectories `ids` of `dataset`.
pub fn hindsight_batch(
    dataset: &Dataset,
    ids: &[usize],
    size: usize,
    chunk_length: usize,
    observations: usize,
    rng: &mut ChaCha8Rng,
    device: &Device,
) -> Result<HindsightBatch> {
    let t_max = dataset.steps();
    if ids.is_empty() || chunk_length > t_max || observations == 0 {
        return Err(BaselineError::Shape(format!(
            "{} trajectories of {t_max} steps cannot give chunks of {chunk_length} actions after \
             {observations} observations",
            ids.len()
        )));
    }
    let d = dataset.num_keypoints() * 3;
    let (mut keypoints, mut gripper, mut goal, mut actions) = (
        Vec::with_capacity(size * observations * d),
        Vec::with_capacity(size * observations * 3),
        Vec::with_capacity(size * d),
        Vec::with_capacity(size * chunk_length * 3),
    );
    let (mut trajectories, mut steps) = (Vec::with_capacity(size), Vec::with_capacity(size));
    for _ in 0..size {
        let i = ids[rng.random_range(0..ids.len())];
        let t = rng.random_range(0..=t_max - chunk_length);
        let later = rng.random_range(t + 1..=t_max);
        let grip = dataset.gripper(i);
        for back in (0..observations).rev() {
            let s = t.saturating_sub(back);
            keypoints.extend_from_slice(dataset.state(i, s));
            gripper.extend_from_slice(&grip[3 * s..3 * s + 3]);
        }
        goal.extend_from_slice(dataset.state(i, later));
        actions.extend_from_slice(&dataset.actions(i)[3 * t..3 * (t + chunk_length)]);
        trajectories.push(i);
        steps.push(t);
    }
    Ok(HindsightBatch {
        keypoints: Tensor::from_vec(keypoints, (size, observations, d), device)?,
        gripper: Tensor::from_vec(gripper, (size, observations, 3), device)?,
        goal: Tensor::from_vec(goal, (size, d), device)?,
        actions: Tensor::from_vec(actions, (size, chunk_length, 3), device)?,
        trajectories,
        steps,
    })
}
