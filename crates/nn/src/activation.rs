//! Mish, x · tanh(softplus(x)), as one fused candle op (forward and backward each a single pass
//! over the data, through [`crate::cpu::mish_forward`] and its backward, in parallel chunks on
//! the current rayon pool: elementwise, so the same bits on any thread count). candle-nn's
//! `mish` is a chain of elementwise ops whose gradient is NaN for large inputs (its softplus
//! overflows).

use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Shape, Tensor};
use rayon::prelude::*;

use crate::cpu::{mish_backward, mish_forward};
use crate::error::Result;
use crate::kernel::{contiguous_f32, same_shape};

/// Mish, elementwise.
pub fn mish(x: &Tensor) -> Result<Tensor> {
    Ok(x.contiguous()?.apply_op1(Mish)?)
}

/// Elements one task takes.
const CHUNK: usize = 1 << 14;

struct Mish;

impl CustomOp1 for Mish {
    fn name(&self) -> &'static str {
        "subdiff-mish"
    }

    fn cpu_fwd(
        &self,
        storage: &CpuStorage,
        layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let x = contiguous_f32(storage, layout, "mish")?;
        let mut y = vec![0f32; x.len()];
        y.par_chunks_mut(CHUNK)
            .zip(x.par_chunks(CHUNK))
            .for_each(|(y, x)| mish_forward(x, y));
        Ok((CpuStorage::F32(y), layout.shape().clone()))
    }

    fn bwd(&self, x: &Tensor, _: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        Ok(Some(x.apply_op2_no_bwd(&grad.contiguous()?, &MishGrad)?))
    }
}

/// (x, dy) ↦ dy · mish′(x).
struct MishGrad;

impl CustomOp2 for MishGrad {
    fn name(&self) -> &'static str {
        "subdiff-mish-grad"
    }

    fn cpu_fwd(
        &self,
        xs: &CpuStorage,
        xl: &Layout,
        gs: &CpuStorage,
        gl: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        same_shape(xl, gl, "mish gradient")?;
        let x = contiguous_f32(xs, xl, "mish")?;
        let g = contiguous_f32(gs, gl, "mish gradient")?;
        let mut dx = vec![0f32; x.len()];
        dx.par_chunks_mut(CHUNK)
            .zip(x.par_chunks(CHUNK).zip(g.par_chunks(CHUNK)))
            .for_each(|(dx, (x, g))| mish_backward(x, g, dx));
        Ok((CpuStorage::F32(dx), xl.shape().clone()))
    }
}
