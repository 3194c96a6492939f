//! AdamW (Loshchilov & Hutter) whose moments can be saved and restored, so that a resumed run
//! continues exactly (candle-nn's optimiser keeps its state private). Weight decay is explicit
//! (candle-nn's default of 0.01 is a trap). Each parameter is updated in place in one pass
//! (candle's composition of the same update is eight ops, each with its own buffer), with the
//! f32 arithmetic of that composition, so the two agree bit for bit.

use std::cell::RefCell;
use std::collections::BTreeMap;

use candle_core::{CpuStorage, InplaceOp2, Layout, Tensor, backprop::GradStore};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{NnError, Result};
use crate::params::Params;

/// AdamW's hyper-parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdamWConfig {
    /// Step size (default 1e-3).
    pub learning_rate: f64,
    /// β₁, the first moment's decay (0.9).
    pub beta1: f64,
    /// β₂, the second moment's decay (0.999).
    pub beta2: f64,
    /// ε, added to √v̂ (1e-8).
    pub epsilon: f64,
    /// Decoupled weight decay per step, times the learning rate (default 0).
    pub weight_decay: f64,
}

impl Default for AdamWConfig {
    fn default() -> Self {
        Self {
            learning_rate: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-8,
            weight_decay: 0.0,
        }
    }
}

impl AdamWConfig {
    /// Checks the fields: a positive finite step size and ε, decays in [0, 1), a finite
    /// non-negative weight decay.
    pub fn validate(&self) -> Result<()> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let problem = if !positive(self.learning_rate) {
            Some(format!(
                "learning_rate must be positive, got {}",
                self.learning_rate
            ))
        } else if !(0.0..1.0).contains(&self.beta1) || !(0.0..1.0).contains(&self.beta2) {
            Some(format!(
                "beta1 and beta2 must be in [0, 1), got {} and {}",
                self.beta1, self.beta2
            ))
        } else if !positive(self.epsilon) {
            Some(format!("epsilon must be positive, got {}", self.epsilon))
        } else if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            Some(format!(
                "weight_decay must be non-negative, got {}",
                self.weight_decay
            ))
        } else {
            None
        };
        problem.map_or(Ok(()), |p| Err(NnError::Config(format!("optimizer: {p}"))))
    }
}

/// The optimiser's state: step count and per-parameter moments, keyed by parameter name.
pub struct AdamW {
    config: AdamWConfig,
    step: u64,
    moments: BTreeMap<String, Moments>,
}

/// One parameter's first and second moments, flat, and its shape.
struct Moments {
    m: Vec<f32>,
    v: Vec<f32>,
    shape: Vec<usize>,
}

impl AdamW {
    /// Zero moments for every parameter of `params`.
    pub fn new(config: AdamWConfig, params: &Params) -> Result<Self> {
        config.validate()?;
        let moments = params
            .vars()
            .map(|(name, var)| {
                let count = var.as_tensor().elem_count();
                let moments = Moments {
                    m: vec![0.0; count],
                    v: vec![0.0; count],
                    shape: var.as_tensor().dims().to_vec(),
                };
                (name.to_string(), moments)
            })
            .collect();
        Ok(Self {
            config,
            step: 0,
            moments,
        })
    }

    /// One update of every parameter that has a gradient in `grads`.
    pub fn step(&mut self, params: &Params, grads: &GradStore) -> Result<()> {
        self.step += 1;
        let c = &self.config;
        let coefficients = Coefficients {
            beta1: c.beta1 as f32,
            one_minus_beta1: (1.0 - c.beta1) as f32,
            beta2: c.beta2 as f32,
            one_minus_beta2: (1.0 - c.beta2) as f32,
            inverse_correction1: (1.0 / (1.0 - c.beta1.powi(self.step as i32))) as f32,
            inverse_correction2: (1.0 / (1.0 - c.beta2.powi(self.step as i32))) as f32,
            epsilon: c.epsilon as f32,
            decay: (1.0 - c.learning_rate * c.weight_decay) as f32,
            learning_rate: c.learning_rate as f32,
        };
        // Parameters in parallel (each element's update depends on itself alone, so the bits
        // do not depend on the threads): the moments and the parameters pair by name.
        let mut work = Vec::with_capacity(self.moments.len());
        for ((name, var), (moment_name, moments)) in params.vars().zip(self.moments.iter_mut()) {
            assert_eq!(
                name, moment_name,
                "moments for every parameter, in name order"
            );
            if let Some(grad) = grads.get(var.as_tensor()) {
                work.push((var.as_tensor(), grad.contiguous()?, moments));
            }
        }
        work.into_par_iter()
            .try_for_each(|(param, grad, moments)| {
                let update = Update {
                    coefficients,
                    moments: RefCell::new(moments),
                };
                param.inplace_op2(&grad, &update)
            })?;
        Ok(())
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Sets the learning rate of the next steps (a schedule's value for the coming step).
    pub fn set_learning_rate(&mut self, learning_rate: f64) {
        self.config.learning_rate = learning_rate;
    }

    /// The moments as named tensors (`<name>.m`, `<name>.v`) for a checkpoint.
    pub fn state(&self) -> Result<Vec<(String, Tensor)>> {
        let device = candle_core::Device::Cpu;
        let mut state = Vec::with_capacity(2 * self.moments.len());
        for (name, moments) in &self.moments {
            for (suffix, values) in [("m", &moments.m), ("v", &moments.v)] {
                let tensor = Tensor::from_slice(values, moments.shape.as_slice(), &device)?;
                state.push((format!("{name}.{suffix}"), tensor));
            }
        }
        Ok(state)
    }

    /// Restores moments saved by [`AdamW::state`] and the step count.
    pub fn restore(&mut self, step: u64, tensors: &BTreeMap<String, Tensor>) -> Result<()> {
        for (name, moments) in self.moments.iter_mut() {
            for (suffix, slot) in [("m", &mut moments.m), ("v", &mut moments.v)] {
                let key = format!("{name}.{suffix}");
                let saved = tensors.get(&key).ok_or_else(|| NnError::missing(&key))?;
                NnError::check_shape(&key, saved.dims(), &moments.shape)?;
                *slot = saved
                    .flatten_all()
                    .and_then(|t| t.to_dtype(candle_core::DType::F32))
                    .and_then(|t| t.to_vec1())
                    .map_err(|e| NnError::malformed(&key, e))?;
            }
        }
        self.step = step;
        Ok(())
    }
}

/// One step's scalars, in f32 as candle's scalar ops apply them.
#[derive(Clone, Copy)]
struct Coefficients {
    beta1: f32,
    one_minus_beta1: f32,
    beta2: f32,
    one_minus_beta2: f32,
    inverse_correction1: f32,
    inverse_correction2: f32,
    epsilon: f32,
    decay: f32,
    learning_rate: f32,
}

/// The in-place update of one parameter from its gradient, advancing its moments.
struct Update<'a> {
    coefficients: Coefficients,
    moments: RefCell<&'a mut Moments>,
}

impl InplaceOp2 for Update<'_> {
    fn name(&self) -> &'static str {
        "subdiff-adamw"
    }

    fn cpu_fwd(
        &self,
        dst: &mut CpuStorage,
        dst_layout: &Layout,
        grad: &CpuStorage,
        grad_layout: &Layout,
    ) -> candle_core::Result<()> {
        let grad = crate::kernel::contiguous_f32(grad, grad_layout, "adamw gradient")?;
        let CpuStorage::F32(values) = dst else {
            candle_core::bail!("adamw: expected an f32 parameter");
        };
        let Some((start, end)) = dst_layout.contiguous_offsets() else {
            candle_core::bail!("adamw: expected a contiguous parameter");
        };
        let param = &mut values[start..end];
        let mut moments = self.moments.borrow_mut();
        let Moments { m, v, .. } = &mut **moments;
        if grad.len() != param.len() || m.len() != param.len() {
            candle_core::bail!("adamw: gradient, moments and parameter sizes differ");
        }
        let k = self.coefficients;
        for (((p, &g), m), v) in param.iter_mut().zip(grad).zip(m).zip(v) {
            *m = *m * k.beta1 + g * k.one_minus_beta1;
            *v = *v * k.beta2 + (g * g) * k.one_minus_beta2;
            let update =
                (*m * k.inverse_correction1) / ((*v * k.inverse_correction2).sqrt() + k.epsilon);
            *p = *p * k.decay - update * k.learning_rate;
        }
        Ok(())
    }
}
