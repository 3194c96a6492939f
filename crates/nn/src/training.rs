//! What a diffusion model's trainer keeps besides the model: AdamW over its parameters and an
//! [`Ema`] of its weights, their part of a checkpoint (the weights by name, `ema.<name>`, the
//! optimiser's moments), and their exact restoration.

use std::collections::BTreeMap;

use candle_core::Tensor;

use crate::adamw::{AdamW, AdamWConfig};
use crate::ema::Ema;
use crate::error::Result;
use crate::params::Params;

/// The optimiser and the average of one model's parameters.
pub struct Training {
    optimizer: AdamW,
    ema: Ema,
}

impl Training {
    /// AdamW by `config` over `params`, and the average starting at their values.
    pub fn new(config: AdamWConfig, params: &Params) -> Result<Self> {
        Ok(Self {
            optimizer: AdamW::new(config, params)?,
            ema: Ema::new(params)?,
        })
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.optimizer.steps()
    }

    /// The learning rate of the next steps.
    pub fn set_learning_rate(&mut self, learning_rate: f64) {
        self.optimizer.set_learning_rate(learning_rate);
    }

    /// One step on `loss`'s gradient, then the average towards the new weights at `ema_decay`.
    pub fn step(&mut self, params: &Params, loss: &Tensor, ema_decay: f64) -> Result<()> {
        self.optimizer.step(params, &loss.backward()?)?;
        self.ema.update(params, ema_decay)
    }

    /// The average.
    pub fn ema(&self) -> &Ema {
        &self.ema
    }

    /// `params`' weights by name, the averages and the optimiser's moments, for a checkpoint.
    pub fn tensors(&self, params: &Params) -> Result<Vec<(String, Tensor)>> {
        let mut tensors: Vec<(String, Tensor)> = params
            .vars()
            .map(|(n, v)| (n.to_string(), v.as_tensor().clone()))
            .collect();
        tensors.extend(self.ema.named_tensors());
        tensors.extend(self.optimizer.state()?);
        Ok(tensors)
    }

    /// Restores `params`, the averages and the optimiser (at `step`) from a checkpoint's
    /// `tensors`; the problem, if one is missing or of another shape.
    pub fn restore(
        &mut self,
        params: &Params,
        step: u64,
        tensors: &BTreeMap<String, Tensor>,
    ) -> Result<()> {
        params.load(tensors, "")?;
        self.ema.restore(tensors)?;
        self.optimizer.restore(step, tensors)
    }
}
