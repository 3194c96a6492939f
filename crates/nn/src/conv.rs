//! A 1-D convolution (stride 1) as unfold + one matrix product. candle 0.11's CPU `conv1d`
//! returns wrong kernel gradients for batches of more than one (checked against finite
//! differences in `tests/nn.rs`). Here the unfolding (im2col) is one fused op whose backward
//! folds the gradient back (col2im), and the product is a single GEMM over all B·L positions
//! (a batched product would broadcast the weight, and its gradient, over the batch).

use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Tensor};

use crate::error::Result;
use crate::kernel::contiguous_f32;

/// y = W ∗ x + b for `x` `[B, C_in, L]`, `weight` `[C_out, C_in, k]`, `bias` `[C_out]`, with
/// `padding` zeros on both ends: `[B, C_out, L + 2·padding − k + 1]`.
pub fn conv1d(
    x: &Tensor,
    weight: &Tensor,
    bias: Option<&Tensor>,
    padding: usize,
) -> Result<Tensor> {
    let (batch, inputs, length) = x.dims3()?;
    let (outputs, _, kernel) = weight.dims3()?;
    let unfold = Unfold {
        kernel,
        padding,
        length,
    };
    let columns = x.contiguous()?.apply_op1(unfold)?;
    let flat = weight.reshape((outputs, inputs * kernel))?;
    let y = columns
        .matmul(&flat.t()?)?
        .reshape((batch, unfold.output_length(), outputs))?
        .transpose(1, 2)?;
    Ok(match bias {
        Some(b) => y.broadcast_add(&b.reshape((1, outputs, 1))?)?,
        None => y,
    })
}

/// `[B, C, L]` ↦ `[B·L_out, C·k]`: row (b, t) holds x[b, c, t + j − padding] at column c·k + j
/// (zero outside), the weight's `[C_out, C·k]` layout.
#[derive(Clone, Copy)]
struct Unfold {
    kernel: usize,
    padding: usize,
    length: usize,
}

impl Unfold {
    fn output_length(&self) -> usize {
        self.length + 2 * self.padding + 1 - self.kernel
    }

    /// The input position read by output position `t`, tap `j`, if inside.
    fn source(&self, t: usize, j: usize) -> Option<usize> {
        (t + j)
            .checked_sub(self.padding)
            .filter(|&s| s < self.length)
    }
}

impl CustomOp1 for Unfold {
    fn name(&self) -> &'static str {
        "subdiff-unfold"
    }

    fn cpu_fwd(
        &self,
        storage: &CpuStorage,
        layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (batch, channels, _) = layout.shape().dims3()?;
        let x = contiguous_f32(storage, layout, "unfold")?;
        let (k, out) = (self.kernel, self.output_length());
        let mut columns = vec![0f32; batch * out * channels * k];
        for (b, rows) in columns.chunks_mut(out * channels * k).enumerate() {
            for (t, row) in rows.chunks_mut(channels * k).enumerate() {
                for c in 0..channels {
                    let signal = &x[(b * channels + c) * self.length..][..self.length];
                    for j in 0..k {
                        if let Some(s) = self.source(t, j) {
                            row[c * k + j] = signal[s];
                        }
                    }
                }
            }
        }
        Ok((
            CpuStorage::F32(columns),
            Shape::from((batch * out, channels * k)),
        ))
    }

    fn bwd(&self, x: &Tensor, _: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let fold = Fold {
            unfold: *self,
            channels: x.dim(1)?,
        };
        Ok(Some(grad.contiguous()?.apply_op1_no_bwd(&fold)?))
    }
}

/// The adjoint of [`Unfold`]: `[B·L_out, C·k]` ↦ `[B, C, L]`, summing every column that read a
/// position.
struct Fold {
    unfold: Unfold,
    channels: usize,
}

impl CustomOp1 for Fold {
    fn name(&self) -> &'static str {
        "subdiff-fold"
    }

    fn cpu_fwd(
        &self,
        storage: &CpuStorage,
        layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let Self { unfold, channels } = self;
        let columns = contiguous_f32(storage, layout, "fold")?;
        let (k, out, length) = (unfold.kernel, unfold.output_length(), unfold.length);
        let batch = layout.shape().dims2()?.0 / out;
        let mut x = vec![0f32; batch * channels * length];
        for (b, rows) in columns.chunks(out * channels * k).enumerate() {
            for (t, row) in rows.chunks(channels * k).enumerate() {
                for c in 0..*channels {
                    let signal = &mut x[(b * channels + c) * length..][..length];
                    for j in 0..k {
                        if let Some(s) = unfold.source(t, j) {
                            signal[s] += row[c * k + j];
                        }
                    }
                }
            }
        }
        Ok((CpuStorage::F32(x), Shape::from((batch, *channels, length))))
    }
}
