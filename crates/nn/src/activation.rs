//! A numerically stable Mish, x · tanh(softplus(x)), with softplus(x) = max(x, 0) +
//! log(1 + e^−|x|). candle-nn's `mish` gives NaN gradients for large inputs (its softplus
//! overflows); every op here has a finite gradient for any finite input.

use candle_core::Tensor;

use crate::error::Result;

/// Mish, elementwise.
pub fn mish(x: &Tensor) -> Result<Tensor> {
    let softplus = (x.relu()? + ((x.abs()?.neg()?.exp()? + 1.0)?.log()?))?;
    Ok((x * softplus.tanh()?)?)
}
