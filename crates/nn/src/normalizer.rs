//! `Normalizer`: a per-feature affine map (x − centre) / scale fit on the data and stored with
//! the checkpoint: the mean and standard deviation ([`Normalizer::fit`]), or the middle and
//! half-width of the data's range ([`Normalizer::fit_range`], Diffuser's min–max choice, which
//! sends every training value into [−1, 1]).

use candle_core::{Device, Tensor};

use crate::error::{NnError, Result};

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

    /// Fits the data's range on `rows` (each of D features): centre (min + max) / 2 and scale
    /// (max − min) / 2, floored at `min_half_range`, so that every row maps into [−1, 1].
    pub fn fit_range<'a>(
        rows: impl Iterator<Item = &'a [f32]>,
        dim: usize,
        min_half_range: f32,
    ) -> Self {
        let (mut lo, mut hi) = (vec![f32::INFINITY; dim], vec![f32::NEG_INFINITY; dim]);
        for row in rows {
            for ((l, h), &x) in lo.iter_mut().zip(hi.iter_mut()).zip(row) {
                *l = l.min(x);
                *h = h.max(x);
            }
        }
        let (mut mean, mut std) = (Vec::with_capacity(dim), Vec::with_capacity(dim));
        for (&l, &h) in lo.iter().zip(&hi) {
            let (l, h) = if l <= h { (l, h) } else { (0.0, 0.0) };
            mean.push(0.5 * (l + h));
            std.push((0.5 * (h - l)).max(min_half_range));
        }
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

    /// The statistics as checkpoint tensors, `normalizer.mean` and `normalizer.std`.
    pub fn named_tensors(&self, device: &Device) -> Result<Vec<(String, Tensor)>> {
        self.named_tensors_as("normalizer", device)
    }

    /// The statistics as checkpoint tensors `<prefix>.mean` and `<prefix>.std` (for a model
    /// with more than one normaliser).
    pub fn named_tensors_as(&self, prefix: &str, device: &Device) -> Result<Vec<(String, Tensor)>> {
        let (mean, std) = self.tensors(device)?;
        Ok(vec![
            (format!("{prefix}.mean"), mean),
            (format!("{prefix}.std"), std),
        ])
    }

    /// Reads the statistics saved by [`Self::named_tensors`]; the problem, if they are missing
    /// or malformed.
    pub fn from_named(tensors: &std::collections::BTreeMap<String, Tensor>) -> Result<Self> {
        Self::from_named_as(tensors, "normalizer")
    }

    /// Reads the statistics saved by [`Self::named_tensors_as`] with `prefix`.
    pub fn from_named_as(
        tensors: &std::collections::BTreeMap<String, Tensor>,
        prefix: &str,
    ) -> Result<Self> {
        let read = |name: &str| -> Result<Vec<f32>> {
            tensors
                .get(name)
                .ok_or_else(|| NnError::missing(name))?
                .to_vec1::<f32>()
                .map_err(|e| NnError::malformed(name, e))
        };
        let (mean, std) = (
            read(&format!("{prefix}.mean"))?,
            read(&format!("{prefix}.std"))?,
        );
        if mean.len() != std.len()
            || !mean.iter().all(|m| m.is_finite())
            || !std.iter().all(|s| s.is_finite() && *s > 0.0)
        {
            let problem = "holds a malformed normaliser (means and deviations of unequal \
                           lengths, not finite, or a deviation not positive)";
            return Err(NnError::malformed(&format!("{prefix}.std"), problem));
        }
        Ok(Self { mean, std })
    }
}
