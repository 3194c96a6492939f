//! The maximum over a group's members as one fused op, its gradient routed to the first
//! largest member: candle's `max` and its backward (a comparison against the broadcast
//! maximum, then a product) take several strided passes on a point-cloud encoder's tall
//! inputs.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Shape, Tensor};

use crate::error::Result;
use crate::kernel::contiguous_f32;

/// The largest of the `K` members of each group, per channel: `x` `[N, K, C]` ↦ `[N, C]`.
pub fn group_max(x: &Tensor) -> Result<Tensor> {
    Ok(x.contiguous()?.apply_op1(GroupMax)?)
}

struct GroupMax;

/// The member holding each channel's maximum in every group (the first, on ties), as
/// `f(group, channel, member index)`.
fn argmax(x: &[f32], members: usize, channels: usize, mut f: impl FnMut(usize, usize, usize)) {
    for (n, group) in x.chunks_exact((members * channels).max(1)).enumerate() {
        let mut best = vec![0usize; channels];
        for (k, row) in group.chunks_exact(channels).enumerate().skip(1) {
            for (c, &v) in row.iter().enumerate() {
                if v > group[best[c] * channels + c] {
                    best[c] = k;
                }
            }
        }
        best.iter().enumerate().for_each(|(c, &k)| f(n, c, k));
    }
}

impl CustomOp1 for GroupMax {
    fn name(&self) -> &'static str {
        "subdiff-group-max"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let (groups, members, channels) = l.shape().dims3()?;
        if members == 0 {
            candle_core::bail!("group max: groups of no members");
        }
        let x = contiguous_f32(s, l, "group max")?;
        let mut y = vec![0f32; groups * channels];
        argmax(x, members, channels, |n, c, k| {
            y[n * channels + c] = x[(n * members + k) * channels + c]
        });
        Ok((CpuStorage::F32(y), Shape::from((groups, channels))))
    }

    fn bwd(&self, x: &Tensor, _: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        Ok(Some(
            x.apply_op2_no_bwd(&grad.contiguous()?, &GroupMaxGrad)?,
        ))
    }
}

/// (x, dy) ↦ dx: each group's gradient on its largest member, zero elsewhere.
struct GroupMaxGrad;

impl CustomOp2 for GroupMaxGrad {
    fn name(&self) -> &'static str {
        "subdiff-group-max-grad"
    }

    fn cpu_fwd(
        &self,
        xs: &CpuStorage,
        xl: &Layout,
        gs: &CpuStorage,
        gl: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (_, members, channels) = xl.shape().dims3()?;
        let x = contiguous_f32(xs, xl, "group max")?;
        let dy = contiguous_f32(gs, gl, "group max gradient")?;
        let mut dx = vec![0f32; x.len()];
        argmax(x, members, channels, |n, c, k| {
            dx[(n * members + k) * channels + c] = dy[n * channels + c]
        });
        Ok((CpuStorage::F32(dx), xl.shape().clone()))
    }
}
