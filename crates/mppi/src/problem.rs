//! What MPPI optimises: a batched evaluation of sampled control sequences, brought by the
//! caller (a simulator's rollout pool, a learned model, a closure), or built by [`Stepwise`]
//! from per-step dynamics and costs.

use rayon::prelude::*;

use crate::error::EvalError;

/// K control sequences `[K,H,du]`, row-major.
#[derive(Debug, Clone, Copy)]
pub struct ControlBatch<'a> {
    data: &'a [f64],
    samples: usize,
    horizon: usize,
    dim: usize,
}

impl<'a> ControlBatch<'a> {
    /// Views `data` as `[samples, horizon, dim]`; `None` if the length does not match.
    pub fn new(data: &'a [f64], samples: usize, horizon: usize, dim: usize) -> Option<Self> {
        (data.len() == samples * horizon * dim).then_some(Self {
            data,
            samples,
            horizon,
            dim,
        })
    }

    /// K.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// H.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// du.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// All controls, `[K,H,du]` row-major.
    pub fn as_slice(&self) -> &'a [f64] {
        self.data
    }

    /// Sequence `k`, `[H,du]`.
    pub fn sample(&self, k: usize) -> &'a [f64] {
        let len = self.horizon * self.dim;
        &self.data[k * len..(k + 1) * len]
    }
}

/// Batched dynamics plus cost: the total cost of each of K control sequences from `start`.
///
/// A closure `FnMut(&S, &ControlBatch, &mut [f64])` is one. A sequence whose rollout failed
/// (a diverged simulation) should get an infinite or NaN cost: MPPI gives it zero weight.
pub trait BatchCost<S: ?Sized> {
    /// Writes the cost of each sequence of `controls` from `start` into `costs` (length K).
    fn evaluate(
        &mut self,
        start: &S,
        controls: &ControlBatch<'_>,
        costs: &mut [f64],
    ) -> Result<(), EvalError>;
}

impl<S: ?Sized, F> BatchCost<S> for F
where
    F: FnMut(&S, &ControlBatch<'_>, &mut [f64]),
{
    fn evaluate(
        &mut self,
        start: &S,
        controls: &ControlBatch<'_>,
        costs: &mut [f64],
    ) -> Result<(), EvalError> {
        self(start, controls, costs);
        Ok(())
    }
}

/// A [`BatchCost`] from per-step parts, evaluated in parallel over samples:
/// cost = Σₜ running(xₜ₊₁, uₜ) + terminal(x_H), with xₜ₊₁ = dynamics(xₜ, uₜ) and x₀ the start.
pub struct Stepwise<D, R, T> {
    /// x' = dynamics(x, u).
    pub dynamics: D,
    /// The cost of reaching x' with u.
    pub running_cost: R,
    /// The cost of the last state.
    pub terminal_cost: T,
}

impl<X, D, R, T> BatchCost<X> for Stepwise<D, R, T>
where
    X: Clone + Sync,
    D: Fn(&X, &[f64]) -> X + Sync,
    R: Fn(&X, &[f64]) -> f64 + Sync,
    T: Fn(&X) -> f64 + Sync,
{
    fn evaluate(
        &mut self,
        start: &X,
        controls: &ControlBatch<'_>,
        costs: &mut [f64],
    ) -> Result<(), EvalError> {
        let dim = controls.dim();
        costs.par_iter_mut().enumerate().for_each(|(k, cost)| {
            let mut x = start.clone();
            let mut total = 0.0;
            for u in controls.sample(k).chunks_exact(dim) {
                x = (self.dynamics)(&x, u);
                total += (self.running_cost)(&x, u);
            }
            *cost = total + (self.terminal_cost)(&x);
        });
        Ok(())
    }
}
