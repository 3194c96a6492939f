//! `Mppi`: model predictive path integral control (Williams et al. 2016), as in the same lab's
//! pytorch_mppi.
//!
//! Each iteration, with U the nominal sequence `[H,du]`:
//! 1. draw ε ~ N(0, Σ) `[K,H,du]`; clamp U + ε to the bounds and recompute ε from the clamped
//!    controls, so that every sample respects the bounds;
//! 2. evaluate the K sequences (the caller's [`BatchCost`]); non-finite costs get zero weight;
//!    with `control_cost` on, each sample's cost also gets pytorch_mppi's control-cost term
//!    λ Σₜ Uₜᵀ Σ⁻¹ εₖₜ;
//! 3. w = softmax(−(c − min c)/λ);
//! 4. U ← U + Σₖ wₖ εₖ (a convex combination of clamped samples, so within bounds too).
//!
//! A command runs `first_iterations` after a reset and `iterations` afterwards, returns the
//! first `u_per_command` controls, then warm-starts: U shifts left by as many steps and its
//! tail becomes `u_init`.

use crate::config::MppiConfig;
use crate::error::{MppiError, Result};
use crate::noise;
use crate::problem::{BatchCost, ControlBatch};

/// What happened in the last iteration of a command.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    /// The lowest sample cost.
    pub min_cost: f64,
    /// The mean of the finite sample costs.
    pub mean_cost: f64,
    /// 1 / Σₖ wₖ²: how many samples carry the update (1 to K).
    pub effective_sample_size: f64,
    /// Samples whose cost was NaN or infinite.
    pub infeasible_samples: usize,
    /// Iterations run by this command.
    pub iterations: usize,
}

/// The result of [`Mppi::command`].
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    /// The controls to execute, `[u_per_command, du]`.
    pub actions: Vec<f64>,
    /// How the optimisation went.
    pub diagnostics: Diagnostics,
}

/// The MPPI optimiser. Owns the nominal sequence and its buffers; the caller owns the world.
pub struct Mppi {
    config: MppiConfig,
    nominal: Vec<f64>,
    noise: Vec<f64>,
    samples: Vec<f64>,
    costs: Vec<f64>,
    weights: Vec<f64>,
    calls: u64,
}

impl Mppi {
    /// An optimiser with the nominal sequence at `u_init`.
    pub fn new(config: MppiConfig) -> Result<Self> {
        config.validate()?;
        let batch = config.num_samples * config.horizon * config.control_dim();
        let mut mppi = Self {
            nominal: Vec::new(),
            noise: vec![0.0; batch],
            samples: vec![0.0; batch],
            costs: vec![0.0; config.num_samples],
            weights: vec![0.0; config.num_samples],
            calls: 0,
            config,
        };
        mppi.reset();
        Ok(mppi)
    }

    /// Back to the state after [`Mppi::new`]: U = u_init everywhere, the next command is a
    /// first one, and the noise streams restart.
    pub fn reset(&mut self) {
        self.nominal = self.config.u_init.repeat(self.config.horizon);
        self.calls = 0;
    }

    /// Optimises from `start` and returns the next controls, then shifts the plan.
    pub fn command<S: ?Sized>(
        &mut self,
        start: &S,
        problem: &mut impl BatchCost<S>,
    ) -> Result<Command> {
        let iterations = if self.calls == 0 {
            self.config.first_iterations
        } else {
            self.config.iterations
        };
        let mut diagnostics = None;
        for iteration in 0..iterations {
            diagnostics = Some(self.iterate(start, problem, iteration as u64)?);
        }
        self.calls += 1;
        let mut diagnostics = diagnostics.expect("at least one iteration, by validation");
        diagnostics.iterations = iterations;
        let shift = self.config.u_per_command * self.config.control_dim();
        let actions = self.nominal[..shift].to_vec();
        self.nominal.rotate_left(shift);
        let tail = self.nominal.len() - shift;
        for (slot, init) in self.nominal[tail..]
            .iter_mut()
            .zip(self.config.u_init.iter().cycle())
        {
            *slot = *init;
        }
        Ok(Command {
            actions,
            diagnostics,
        })
    }

    /// One sample–evaluate–update iteration.
    fn iterate<S: ?Sized>(
        &mut self,
        start: &S,
        problem: &mut impl BatchCost<S>,
        iteration: u64,
    ) -> Result<Diagnostics> {
        let config = &self.config;
        let du = config.control_dim();
        noise::fill(
            &mut self.noise,
            &config.noise_sigma,
            config.seed,
            self.calls,
            iteration,
        );
        for (sample, noise) in self
            .samples
            .chunks_exact_mut(self.nominal.len())
            .zip(self.noise.chunks_exact_mut(self.nominal.len()))
        {
            for (j, ((u, eps), nominal)) in sample
                .iter_mut()
                .zip(noise.iter_mut())
                .zip(&self.nominal)
                .enumerate()
            {
                let d = j % du;
                *u = (nominal + *eps).clamp(config.u_min[d], config.u_max[d]);
                *eps = *u - nominal;
            }
        }
        let batch = ControlBatch::new(&self.samples, config.num_samples, config.horizon, du)
            .expect("buffers sized from the config");
        problem
            .evaluate(start, &batch, &mut self.costs)
            .map_err(MppiError::Evaluation)?;
        if config.control_cost {
            for (cost, noise) in self
                .costs
                .iter_mut()
                .zip(self.noise.chunks_exact(self.nominal.len()))
            {
                let term: f64 = (0..noise.len())
                    .map(|j| self.nominal[j] * noise[j] / config.noise_sigma[j % du])
                    .sum();
                *cost += config.temperature * term;
            }
        }
        let diagnostics = softmax_weights(&self.costs, config.temperature, &mut self.weights)?;
        for (w, noise) in self
            .weights
            .iter()
            .zip(self.noise.chunks_exact(self.nominal.len()))
        {
            for (u, eps) in self.nominal.iter_mut().zip(noise) {
                *u += w * eps;
            }
        }
        Ok(diagnostics)
    }

    /// The current nominal sequence U, `[H,du]` (after a command: already shifted).
    pub fn nominal(&self) -> &[f64] {
        &self.nominal
    }

    /// Replaces the nominal sequence (for example, with a plan from elsewhere); values are
    /// clamped to the bounds.
    pub fn set_nominal(&mut self, nominal: &[f64]) -> Result<()> {
        if nominal.len() != self.nominal.len() {
            return Err(MppiError::Shape {
                name: "nominal",
                expected: self.nominal.len(),
                got: nominal.len(),
            });
        }
        let du = self.config.control_dim();
        for (j, (slot, u)) in self.nominal.iter_mut().zip(nominal).enumerate() {
            *slot = u.clamp(self.config.u_min[j % du], self.config.u_max[j % du]);
        }
        Ok(())
    }

    /// The controls sampled in the last iteration, `[K,H,du]`.
    pub fn samples(&self) -> ControlBatch<'_> {
        let c = &self.config;
        ControlBatch::new(&self.samples, c.num_samples, c.horizon, c.control_dim())
            .expect("sized from the config")
    }

    /// The sample costs of the last iteration, `[K]`.
    pub fn costs(&self) -> &[f64] {
        &self.costs
    }

    /// The sample weights of the last iteration, `[K]`, summing to 1.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The configuration.
    pub fn config(&self) -> &MppiConfig {
        &self.config
    }
}

/// w = softmax(−(c − min c)/λ) over the finite costs (others get 0), plus the diagnostics.
fn softmax_weights(costs: &[f64], temperature: f64, weights: &mut [f64]) -> Result<Diagnostics> {
    let finite = || costs.iter().copied().filter(|c| c.is_finite());
    let count = finite().count();
    if count == 0 {
        return Err(MppiError::AllSamplesInfeasible {
            samples: costs.len(),
        });
    }
    let min_cost = finite().fold(f64::INFINITY, f64::min);
    let mean_cost = finite().sum::<f64>() / count as f64;
    let mut total = 0.0;
    for (w, c) in weights.iter_mut().zip(costs) {
        *w = if c.is_finite() {
            (-(c - min_cost) / temperature).exp()
        } else {
            0.0
        };
        total += *w;
    }
    // total ≥ 1: the best sample has weight exp(0).
    let mut squares = 0.0;
    for w in weights.iter_mut() {
        *w /= total;
        squares += *w * *w;
    }
    Ok(Diagnostics {
        min_cost,
        mean_cost,
        effective_sample_size: 1.0 / squares,
        infeasible_samples: costs.len() - count,
        iterations: 0,
    })
}
