//! Mish, x · tanh(softplus(x)), as one fused op (forward and backward each a single pass over
//! the data, one exponential per element). candle-nn's `mish` is a chain of elementwise ops
//! whose gradient is NaN for large inputs (its softplus overflows). Here tanh(softplus(x)) =
//! n / (n + 2) with n = eˣ (eˣ + 2), which is 1 to f32 precision beyond x = 20 (taken as such,
//! so nothing overflows), and the derivative t + x · sigmoid(x) · (1 − t²) is finite for every
//! finite input.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Shape, Tensor};

use crate::error::Result;
use crate::kernel::{contiguous_f32, same_shape};

/// Mish, elementwise.
pub fn mish(x: &Tensor) -> Result<Tensor> {
    Ok(x.contiguous()?.apply_op1(Mish)?)
}

/// Beyond this, tanh(softplus(x)) is 1 in f32.
const SATURATED: f32 = 20.0;

/// (tanh(softplus(x)), sigmoid(x)).
fn tanh_softplus(x: f32) -> (f32, f32) {
    if x > SATURATED {
        return (1.0, 1.0);
    }
    let e = x.exp();
    let n = e * (e + 2.0);
    (n / (n + 2.0), e / (1.0 + e))
}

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
        let y: Vec<f32> = x.iter().map(|&x| x * tanh_softplus(x).0).collect();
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
        let dx = x
            .iter()
            .zip(g)
            .map(|(&x, &g)| {
                let (t, sigmoid) = tanh_softplus(x);
                g * (t + x * sigmoid * (1.0 - t * t))
            })
            .collect();
        Ok((CpuStorage::F32(dx), xl.shape().clone()))
    }
}
