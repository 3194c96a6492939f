//! An exponential moving average of a model's weights, paired with them by name: what a
//! diffusion model samples from, saved beside the weights as `ema.<name>`.

use std::collections::BTreeMap;

use candle_core::Tensor;

use crate::error::{NnError, Result};
use crate::params::Params;

/// The averages, one per parameter.
#[derive(Debug, Clone)]
pub struct Ema {
    averages: BTreeMap<String, Tensor>,
}

impl Ema {
    /// Averages starting at `params`' current values.
    pub fn new(params: &Params) -> Result<Self> {
        let averages = params
            .vars()
            .map(|(n, v)| Ok((n.to_string(), v.as_tensor().copy()?.detach())))
            .collect::<Result<_>>()?;
        Ok(Self { averages })
    }

    /// Moves each average towards its parameter: a ← decay · a + (1 − decay) · p.
    pub fn update(&mut self, params: &Params, decay: f64) -> Result<()> {
        for (name, var) in params.vars() {
            let average = self
                .averages
                .get_mut(name)
                .expect("an average per parameter");
            // Detached: an average computed from the variable would carry the op graph back
            // through every earlier average, and the run's memory would grow by a copy of the
            // weights each step.
            *average = ((&*average * decay)? + (var.as_tensor().detach() * (1.0 - decay))?)?;
        }
        Ok(())
    }

    /// The averages by parameter name.
    pub fn averages(&self) -> &BTreeMap<String, Tensor> {
        &self.averages
    }

    /// The averages named for a checkpoint, `ema.<name>`.
    pub fn named_tensors(&self) -> impl Iterator<Item = (String, Tensor)> + '_ {
        self.averages
            .iter()
            .map(|(n, t)| (format!("ema.{n}"), t.clone()))
    }

    /// Takes the averages from a checkpoint's `tensors`; the problem names the first one
    /// missing or of another shape.
    pub fn restore(&mut self, tensors: &BTreeMap<String, Tensor>) -> Result<()> {
        for (name, average) in self.averages.iter_mut() {
            let key = format!("ema.{name}");
            let saved = tensors.get(&key).ok_or_else(|| NnError::missing(&key))?;
            NnError::check_shape(&key, saved.dims(), average.dims())?;
            *average = saved.clone();
        }
        Ok(())
    }
}
