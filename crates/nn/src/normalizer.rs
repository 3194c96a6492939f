//! `Normalizer`: per-feature mean and standard deviation fit on the data, applied as
//! (x − mean) / std and stored with the checkpoint.

use candle_core::{Device, Tensor};

use crate::error::Result;

/// Per-feature statistics of D features.
#[derive(Debug, Clone, PartialEq)]
pub struct Normalizer {
    mean: Vec<f32>,
    std: Vec<f32>,
}

impl Normalizer {
    /// Fits on `rows` (each of D features); a feature's std is floored at `min_std`.
    pub fn fit<'a>(rows: impl Iterator<Item = &'a [f32]>, dim: usize, min_std: f32) -> Self {
        let (mut sum, mut sq, mut n) = (vec![0.0f64; dim], vec![0.0f64; dim], 0usize);
        for row in rows {
            for ((s, q), &x) in sum.iter_mut().zip(sq.iter_mut()).zip(row) {
                *s += f64::from(x);
                *q += f64::from(x) * f64::from(x);
            }
            n += 1;
        }
        let n = n.max(1) as f64;
        let mean: Vec<f32> = sum.iter().map(|s| (s / n) as f32).collect();
        let std = sum
            .iter()
            .zip(&sq)
            .map(|(s, q)| (((q / n) - (s / n).powi(2)).max(0.0).sqrt() as f32).max(min_std))
            .collect();
        Self { mean, std }
    }

    /// From saved statistics.
    pub fn from_parts(mean: Vec<f32>, std: Vec<f32>) -> Self {
        Self { mean, std }
    }

    /// D.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// (x − mean) / std for `x` of shape `[..., D]`.
    pub fn normalize(&self, x: &Tensor) -> Result<Tensor> {
        let (mean, std) = self.tensors(x.device())?;
        Ok(x.broadcast_sub(&mean)?.broadcast_div(&std)?)
    }

    /// x · std + mean for `x` of shape `[..., D]`.
    pub fn denormalize(&self, x: &Tensor) -> Result<Tensor> {
        let (mean, std) = self.tensors(x.device())?;
        Ok(x.broadcast_mul(&std)?.broadcast_add(&mean)?)
    }

    /// The statistics as `[D]` tensors (mean, std).
    pub fn tensors(&self, device: &Device) -> Result<(Tensor, Tensor)> {
        Ok((
            Tensor::new(self.mean.as_slice(), device)?,
            Tensor::new(self.std.as_slice(), device)?,
        ))
    }
}
