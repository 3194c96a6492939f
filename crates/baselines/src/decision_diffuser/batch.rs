//! Training samples of the Decision Diffuser: windows of `plan_length` consecutive states of a
//! trajectory, their start uniform in 0 … T − 1 and the states past the trajectory's end T its
//! last one repeated (the end padding of Diffuser's and Decision Diffuser's loaders: without
//! it, a plan as long as the trajectories could start only at their first states, and the
//! model would never see o_cur elsewhere); the first and last states of a window are the ones
//! the model is given. For the inverse dynamics, transitions (o_t, o_{t+1}, gripper_t, u_t) at
//! a step uniform in 0 … T − 1 of a trajectory drawn on its own.

use candle_core::{Device, Tensor};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use subdiff_dataset::Dataset;

use crate::error::{BaselineError, Result};

/// A batch of B windows and B transitions, in metres.
pub struct WindowBatch {
    /// The windows' states, `[B, H, D]`.
    pub states: Tensor,
    /// The transitions' states at t, `[B, D]`.
    pub from: Tensor,
    /// Their states at t + 1, `[B, D]`.
    pub to: Tensor,
    /// The gripper at t, `[B, 3]`.
    pub gripper: Tensor,
    /// The action u_t, `[B, 3]`.
    pub actions: Tensor,
}

/// Draws `size` windows of `plan_length` states and `size` transitions from the trajectories
/// `ids` of `dataset`.
pub fn window_batch(
    dataset: &Dataset,
    ids: &[usize],
    size: usize,
    plan_length: usize,
    rng: &mut ChaCha8Rng,
    device: &Device,
) -> Result<WindowBatch> {
    let t_max = dataset.steps();
    if ids.is_empty() || t_max == 0 || plan_length < 2 {
        return Err(BaselineError::Shape(format!(
            "{} trajectories of {} states cannot give windows of {plan_length} states",
            ids.len(),
            t_max + 1
        )));
    }
    let d = dataset.num_keypoints() * 3;
    let mut states = Vec::with_capacity(size * plan_length * d);
    let (mut from, mut to) = (Vec::with_capacity(size * d), Vec::with_capacity(size * d));
    let (mut gripper, mut actions) = (Vec::with_capacity(size * 3), Vec::with_capacity(size * 3));
    for _ in 0..size {
        let i = ids[rng.random_range(0..ids.len())];
        let start = rng.random_range(0..t_max);
        for s in start..start + plan_length {
            states.extend_from_slice(dataset.state(i, s.min(t_max)));
        }
        let i = ids[rng.random_range(0..ids.len())];
        let t = rng.random_range(0..t_max);
        from.extend_from_slice(dataset.state(i, t));
        to.extend_from_slice(dataset.state(i, t + 1));
        gripper.extend_from_slice(&dataset.gripper(i)[3 * t..3 * t + 3]);
        actions.extend_from_slice(&dataset.actions(i)[3 * t..3 * t + 3]);
    }
    Ok(WindowBatch {
        states: Tensor::from_vec(states, (size, plan_length, d), device)?,
        from: Tensor::from_vec(from, (size, d), device)?,
        to: Tensor::from_vec(to, (size, d), device)?,
        gripper: Tensor::from_vec(gripper, (size, 3), device)?,
        actions: Tensor::from_vec(actions, (size, 3), device)?,
    })
}
