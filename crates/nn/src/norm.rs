//! Group normalisation as one fused op: y = γ_c (x − μ_g) / √(σ²_g + ε) + β_c over groups of
//! C/G consecutive channels of `[B, C, L]`, with its backward written out (candle-nn's
//! `GroupNorm` is a chain of a dozen ops, each with its own pass and buffer, forward and back).
//! Statistics accumulate in f64.

use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};
use rayon::prelude::*;

use crate::error::{NnError, Result};
use crate::kernel::{contiguous_f32, unpack_gradients};

/// GroupNorm of `x` `[B, C, L]` with `groups` groups (C a multiple), affine `weight` and `bias`
/// `[C]`.
pub fn group_norm(
    x: &Tensor,
    weight: &Tensor,
    bias: &Tensor,
    groups: usize,
    epsilon: f64,
) -> Result<Tensor> {
    let (_, channels, _) = x.dims3()?;
    if groups == 0 || !channels.is_multiple_of(groups) {
        return Err(NnError::Shape(format!(
            "group norm: {channels} channels in {groups} groups"
        )));
    }
    let op = GroupNorm { groups, epsilon };
    Ok(x.contiguous()?
        .apply_op3(&weight.contiguous()?, &bias.contiguous()?, op)?)
}

#[derive(Clone, Copy)]
struct GroupNorm {
    groups: usize,
    epsilon: f64,
}

/// One group's values and its normalisation: (mean, 1/σ).
fn statistics(values: &[f32], epsilon: f64) -> (f32, f32) {
    let n = values.len() as f64;
    let mean = values.iter().map(|&v| v as f64).sum::<f64>() / n;
    let variance = values
        .iter()
        .map(|&v| (v as f64 - mean).powi(2))
        .sum::<f64>()
        / n;
    (mean as f32, (1.0 / (variance + epsilon).sqrt()) as f32)
}

impl CustomOp3 for GroupNorm {
    fn name(&self) -> &'static str {
        "subdiff-group-norm"
    }

    fn cpu_fwd(
        &self,
        xs: &CpuStorage,
        xl: &Layout,
        ws: &CpuStorage,
        wl: &Layout,
        bs: &CpuStorage,
        bl: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (_, channels, length) = xl.shape().dims3()?;
        let x = contiguous_f32(xs, xl, "group norm")?;
        let w = contiguous_f32(ws, wl, "group norm weight")?;
        let b = contiguous_f32(bs, bl, "group norm bias")?;
        let per_group = channels / self.groups;
        let mut y = vec![0f32; x.len()];
        // Groups are independent: in parallel, the same bits on any thread count.
        y.par_chunks_mut((per_group * length).max(1))
            .zip(x.par_chunks((per_group * length).max(1)))
            .enumerate()
            .for_each(|(group, (y, x))| {
                let (mean, rstd) = statistics(x, self.epsilon);
                let first = (group % self.groups) * per_group;
                for (c, (x, y)) in x.chunks(length).zip(y.chunks_mut(length)).enumerate() {
                    let (scale, shift) = (
                        w[first + c] * rstd,
                        b[first + c] - mean * w[first + c] * rstd,
                    );
                    for (y, &x) in y.iter_mut().zip(x) {
                        *y = x * scale + shift;
                    }
                }
            });
        Ok((CpuStorage::F32(y), xl.shape().clone()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        weight: &Tensor,
        bias: &Tensor,
        _: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let packed = x.apply_op3_no_bwd(weight, &grad.contiguous()?, &GroupNormGrad(*self))?;
        unpack_gradients(&packed, x, weight, bias)
    }
}

/// (x, γ, dy) ↦ [dx (flattened), dγ, dβ] in one buffer.
struct GroupNormGrad(GroupNorm);

impl CustomOp3 for GroupNormGrad {
    fn name(&self) -> &'static str {
        "subdiff-group-norm-grad"
    }

    fn cpu_fwd(
        &self,
        xs: &CpuStorage,
        xl: &Layout,
        ws: &CpuStorage,
        wl: &Layout,
        gs: &CpuStorage,
        gl: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let GroupNorm { groups, epsilon } = self.0;
        let (_, channels, length) = xl.shape().dims3()?;
        let x = contiguous_f32(xs, xl, "group norm")?;
        let w = contiguous_f32(ws, wl, "group norm weight")?;
        let dy = contiguous_f32(gs, gl, "group norm gradient")?;
        let per_group = channels / groups;
        let n = (per_group * length) as f64;
        let chunk = per_group * length;
        let mut dx = vec![0f32; x.len()];
        // Each group's dx, and its channels' (dγ, dβ) terms, in parallel; the terms are then
        // summed in group order, so the bits do not depend on the thread count.
        let terms: Vec<Vec<(f32, f32)>> = dx
            .par_chunks_mut(chunk.max(1))
            .zip(x.par_chunks(chunk.max(1)).zip(dy.par_chunks(chunk.max(1))))
            .enumerate()
            .map(|(group, (dx, (x, dy)))| {
                let (mean, rstd) = statistics(x, epsilon);
                let first = (group % groups) * per_group;
                // mean(g) and mean(g · x̂) over the group, g = dy · γ.
                let (mut sum_g, mut sum_gx) = (0f64, 0f64);
                let mut terms = Vec::with_capacity(per_group);
                for (c, (x, dy)) in x.chunks(length).zip(dy.chunks(length)).enumerate() {
                    let (mut sum_dy, mut sum_dyx) = (0f64, 0f64);
                    for (&x, &dy) in x.iter().zip(dy) {
                        let x_hat = ((x - mean) * rstd) as f64;
                        sum_dy += dy as f64;
                        sum_dyx += dy as f64 * x_hat;
                    }
                    terms.push((sum_dyx as f32, sum_dy as f32));
                    sum_g += sum_dy * w[first + c] as f64;
                    sum_gx += sum_dyx * w[first + c] as f64;
                }
                let (mean_g, mean_gx) = ((sum_g / n) as f32, (sum_gx / n) as f32);
                for (c, ((x, dy), dx)) in x
                    .chunks(length)
                    .zip(dy.chunks(length))
                    .zip(dx.chunks_mut(length))
                    .enumerate()
                {
                    let gamma = w[first + c];
                    for ((&x, &dy), dx) in x.iter().zip(dy).zip(dx.iter_mut()) {
                        let x_hat = (x - mean) * rstd;
                        *dx = rstd * (dy * gamma - mean_g - x_hat * mean_gx);
                    }
                }
                terms
            })
            .collect();
        let mut out = dx;
        out.resize(x.len() + 2 * channels, 0.0);
        let (_, dwb) = out.split_at_mut(x.len());
        let (dw, db) = dwb.split_at_mut(channels);
        for (group, terms) in terms.iter().enumerate() {
            let first = (group % groups) * per_group;
            for (c, &(dyx, dy)) in terms.iter().enumerate() {
                dw[first + c] += dyx;
                db[first + c] += dy;
            }
        }
        Ok((CpuStorage::F32(out), Shape::from(x.len() + 2 * channels)))
    }
}
