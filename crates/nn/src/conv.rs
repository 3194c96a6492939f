//! A 1-D convolution (stride 1) as unfold + matmul. candle 0.11's CPU `conv1d` returns wrong
//! kernel gradients for batches of more than one (checked against finite differences in
//! `tests/nn.rs`); this one is built from ops whose gradients are right.

use candle_core::Tensor;

use crate::error::Result;

/// y = W ∗ x + b for `x` `[B, C_in, L]`, `weight` `[C_out, C_in, k]`, `bias` `[C_out]`, with
/// `padding` zeros on both ends: `[B, C_out, L + 2·padding − k + 1]`.
pub fn conv1d(
    x: &Tensor,
    weight: &Tensor,
    bias: Option<&Tensor>,
    padding: usize,
) -> Result<Tensor> {
    let (batch, inputs, _) = x.dims3()?;
    let (outputs, _, kernel) = weight.dims3()?;
    let padded = if padding > 0 {
        x.pad_with_zeros(2, padding, padding)?
    } else {
        x.clone()
    };
    let length = padded.dim(2)? + 1 - kernel;
    let windows: Vec<Tensor> = (0..kernel)
        .map(|j| padded.narrow(2, j, length))
        .collect::<Result<_, _>>()?;
    // [B, C_in, k, L] → [B, L, C_in·k], matching the weight's [C_out, C_in·k] layout.
    let columns = Tensor::stack(&windows, 2)?
        .reshape((batch, inputs * kernel, length))?
        .transpose(1, 2)?;
    let flat = weight.reshape((outputs, inputs * kernel))?;
    let y = columns.broadcast_matmul(&flat.t()?)?.transpose(1, 2)?;
    Ok(match bias {
        Some(b) => y.broadcast_add(&b.reshape((1, outputs, 1))?)?,
        None => y,
    })
}
