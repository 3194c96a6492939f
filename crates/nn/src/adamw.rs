//! AdamW (Loshchilov & Hutter) whose moments can be saved and restored, so that a resumed run
//! continues exactly (candle-nn's optimiser keeps its state private). Weight decay is explicit
//! (candle-nn's default of 0.01 is a trap).

use std::collections::BTreeMap;

use candle_core::{Tensor, backprop::GradStore};
use serde::{Deserialize, Serialize};

use crate::error::Result;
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

/// The optimiser's state: step count and per-parameter moments, keyed by parameter name.
pub struct AdamW {
    config: AdamWConfig,
    step: u64,
    moments: BTreeMap<String, (Tensor, Tensor)>,
}

impl AdamW {
    /// Zero moments for every parameter of `params`.
    pub fn new(config: AdamWConfig, params: &Params) -> Result<Self> {
        let moments = params
            .vars()
            .map(|(name, var)| {
                Ok((
                    name.to_string(),
                    (var.as_tensor().zeros_like()?, var.as_tensor().zeros_like()?),
                ))
            })
            .collect::<Result<_>>()?;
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
        let (b1, b2) = (c.beta1, c.beta2);
        let correction1 = 1.0 - b1.powi(self.step as i32);
        let correction2 = 1.0 - b2.powi(self.step as i32);
        for (name, var) in params.vars() {
            let Some(grad) = grads.get(var.as_tensor()) else {
                continue;
            };
            let (m, v) = self
                .moments
                .get_mut(name)
                .expect("moments for every parameter");
            *m = ((&*m * b1)? + (grad * (1.0 - b1))?)?;
            *v = ((&*v * b2)? + (grad.sqr()? * (1.0 - b2))?)?;
            let update = ((&*m / correction1)? / ((&*v / correction2)?.sqrt()? + c.epsilon)?)?;
            let decayed = (var.as_tensor() * (1.0 - c.learning_rate * c.weight_decay))?;
            var.set(&(decayed - (update * c.learning_rate)?)?)?;
        }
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
    pub fn state(&self) -> Vec<(String, Tensor)> {
        self.moments
            .iter()
            .flat_map(|(name, (m, v))| {
                [
                    (format!("{name}.m"), m.clone()),
                    (format!("{name}.v"), v.clone()),
                ]
            })
            .collect()
    }

    /// Restores moments saved by [`AdamW::state`] and the step count.
    pub fn restore(
        &mut self,
        step: u64,
        tensors: &BTreeMap<String, Tensor>,
    ) -> std::result::Result<(), String> {
        for (name, (m, v)) in self.moments.iter_mut() {
            for (suffix, slot) in [("m", m), ("v", v)] {
                let key = format!("{name}.{suffix}");
                let saved = tensors
                    .get(&key)
                    .ok_or_else(|| format!("missing optimiser state `{key}`"))?;
                if saved.dims() != slot.dims() {
                    return Err(format!(
                        "optimiser state `{key}` has shape {:?}, expected {:?}",
                        saved.dims(),
                        slot.dims()
                    ));
                }
                *slot = saved.clone();
            }
        }
        self.step = step;
        Ok(())
    }
}
