//! A linear layer y = x Wᵀ + b on rows as one fused op, forward and backward through
//! [`cpu::Linear`](crate::cpu::Linear): candle's composition (a matmul, a broadcast add) sums
//! the bias's gradient with a strided reduction that costs more than the products on the tall
//! inputs of a point-cloud encoder. Rows run in parallel on the current rayon pool in fixed
//! chunks, the weight's and the bias's gradients summed chunk by chunk in order, so that the
//! bits do not depend on the thread count.

use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};
use rayon::prelude::*;

use crate::cpu::Linear;
use crate::error::{NnError, Result};
use crate::kernel::{contiguous_f32, pack_gradients, unpack_gradients};

/// Rows one task multiplies at once, and whose parameter gradients it sums.
const CHUNK: usize = 2048;

/// `x Wᵀ + b` for `x` `[rows, in]`, `weight` `[out, in]` and `bias` `[out]`: `[rows, out]`.
pub fn linear(x: &Tensor, weight: &Tensor, bias: &Tensor) -> Result<Tensor> {
    let (_, inputs) = x.dims2()?;
    let (outputs, weight_inputs) = weight.dims2()?;
    if weight_inputs != inputs || bias.dims() != [outputs] {
        return Err(NnError::Shape(format!(
            "linear: input of {inputs} features, weight {:?}, bias {:?}",
            weight.dims(),
            bias.dims()
        )));
    }
    let layer = Linear { inputs, outputs };
    Ok(x.contiguous()?
        .apply_op3(&weight.contiguous()?, &bias.contiguous()?, Fused(layer))?)
}

/// (x, W, b) ↦ y.
struct Fused(Linear);

impl CustomOp3 for Fused {
    fn name(&self) -> &'static str {
        "subdiff-linear"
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
        let Linear { inputs, outputs } = self.0;
        let x = contiguous_f32(xs, xl, "linear")?;
        let weight = contiguous_f32(ws, wl, "linear weight")?;
        let bias = contiguous_f32(bs, bl, "linear bias")?;
        let rows = x.len() / inputs.max(1);
        let mut y = vec![0f32; rows * outputs];
        y.par_chunks_mut((CHUNK * outputs).max(1))
            .zip(x.par_chunks((CHUNK * inputs).max(1)))
            .for_each(|(y, x)| self.0.forward(x, weight, bias, y));
        Ok((CpuStorage::F32(y), Shape::from((rows, outputs))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        weight: &Tensor,
        bias: &Tensor,
        _: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let packed = x.apply_op3_no_bwd(weight, &grad.contiguous()?, &Grad(self.0))?;
        unpack_gradients(&packed, x, weight, bias)
    }
}

/// (x, W, dy) ↦ [dx, dW, db] flattened in one buffer.
struct Grad(Linear);

impl CustomOp3 for Grad {
    fn name(&self) -> &'static str {
        "subdiff-linear-grad"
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
        let Linear { inputs, outputs } = self.0;
        let x = contiguous_f32(xs, xl, "linear")?;
        let weight = contiguous_f32(ws, wl, "linear weight")?;
        let dy = contiguous_f32(gs, gl, "linear gradient")?;
        let n_w = inputs * outputs;
        let mut dx = vec![0f32; x.len()];
        let sums: Vec<Vec<f32>> = dx
            .par_chunks_mut((CHUNK * inputs).max(1))
            .zip(x.par_chunks((CHUNK * inputs).max(1)))
            .zip(dy.par_chunks((CHUNK * outputs).max(1)))
            .map(|((dx, x), dy)| {
                let mut sums = vec![0f32; n_w + outputs];
                let (dw, db) = sums.split_at_mut(n_w);
                self.0.backward(x, weight, dy, dw, db, Some(dx));
                sums
            })
            .collect();
        Ok(pack_gradients(dx, &sums))
    }
}
