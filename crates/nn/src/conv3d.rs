//! A 3-D convolution (any stride, zero padding) as unfold + one matrix product, like
//! [`conv1d`](crate::conv1d): candle 0.11 has no `conv3d`. The unfolding (im2col over volumes)
//! is one op whose backward folds the gradient back (col2im); the product is a single GEMM
//! over every output voxel of every sample, whose gradients candle derives.

use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Tensor};

use crate::error::{NnError, Result};
use crate::kernel::contiguous_f32;

/// y = W ∗ x + b for `x` `[B, C_in, D, H, W]`, `weight` `[C_out, C_in, k_d, k_h, k_w]`, `bias`
/// `[C_out]`, sampling every `stride`-th voxel of the input padded with `padding` zeros on
/// each side: `[B, C_out, D', H', W']` with n' = (n + 2·padding − k) / stride + 1.
pub fn conv3d(
    x: &Tensor,
    weight: &Tensor,
    bias: Option<&Tensor>,
    stride: usize,
    padding: usize,
) -> Result<Tensor> {
    let (batch, inputs, d, h, w) = x.dims5()?;
    let (outputs, weight_inputs, kd, kh, kw) = weight.dims5()?;
    if weight_inputs != inputs || stride == 0 {
        return Err(NnError::Shape(format!(
            "conv3d: input of {inputs} channels, weight of {weight_inputs}, stride {stride}"
        )));
    }
    let windows = Windows {
        input: [d, h, w],
        kernel: [kd, kh, kw],
        stride,
        padding,
    };
    let out = windows.output()?;
    let columns = x.contiguous()?.apply_op1(Unfold(windows))?;
    let flat = weight.reshape((outputs, inputs * kd * kh * kw))?;
    let y = columns
        .matmul(&flat.t()?)?
        .reshape((batch, out.iter().product::<usize>(), outputs))?
        .transpose(1, 2)?
        .reshape((batch, outputs, out[0], out[1], out[2]))?;
    Ok(match bias {
        Some(b) => y.broadcast_add(&b.reshape((1, outputs, 1, 1, 1))?)?,
        None => y,
    })
}

/// Where the convolution's windows fall in the input.
#[derive(Clone, Copy, Debug)]
struct Windows {
    input: [usize; 3],
    kernel: [usize; 3],
    stride: usize,
    padding: usize,
}

impl Windows {
    /// The output size along each axis; an error if the kernel does not fit.
    fn output(&self) -> Result<[usize; 3]> {
        let mut out = [0; 3];
        for ((out, &n), &k) in out.iter_mut().zip(&self.input).zip(&self.kernel) {
            let padded = n + 2 * self.padding;
            if k == 0 || k > padded {
                return Err(NnError::Shape(format!(
                    "conv3d: a kernel of {:?} does not fit an input of {:?} padded by {}",
                    self.kernel, self.input, self.padding
                )));
            }
            *out = (padded - k) / self.stride + 1;
        }
        Ok(out)
    }

    /// Calls `f(column, voxel)` for every element of the unfolded matrix
    /// `[B·D'·H'·W', C·k_d·k_h·k_w]` that reads an input voxel (not padding): its flat index,
    /// and the flat index of the voxel in the contiguous `[B, C, D, H, W]` input. Row
    /// ((b·D' + i)·H' + j)·W' + l holds, at column ((c·k_d + a)·k_h + e)·k_w + f, the voxel
    /// (i·s + a − p, j·s + e − p, l·s + f − p) of channel c: the weight's layout.
    fn visit(&self, batch: usize, channels: usize, mut f: impl FnMut(usize, usize)) {
        let Ok(out) = self.output() else { return };
        let [kd, kh, kw] = self.kernel;
        let [d, h, w] = self.input;
        let taps = kd * kh * kw;
        let cols = channels * taps;
        let source = |o: usize, k: usize, n: usize| {
            (o * self.stride + k)
                .checked_sub(self.padding)
                .filter(|&s| s < n)
        };
        let mut row = 0;
        for b in 0..batch {
            for i in 0..out[0] {
                for j in 0..out[1] {
                    for l in 0..out[2] {
                        for c in 0..channels {
                            let volume = (b * channels + c) * d * h * w;
                            for a in 0..kd {
                                let Some(z) = source(i, a, d) else { continue };
                                for e in 0..kh {
                                    let Some(y) = source(j, e, h) else { continue };
                                    for g in 0..kw {
                                        let Some(x) = source(l, g, w) else { continue };
                                        let column = c * taps + (a * kh + e) * kw + g;
                                        f(row * cols + column, volume + (z * h + y) * w + x);
                                    }
                                }
                            }
                        }
                        row += 1;
                    }
                }
            }
        }
    }
}

/// `[B, C, D, H, W]` ↦ the windows `[B·D'·H'·W', C·k_d·k_h·k_w]` (zero where they read padding).
struct Unfold(Windows);

impl CustomOp1 for Unfold {
    fn name(&self) -> &'static str {
        "subdiff-unfold3d"
    }

    fn cpu_fwd(
        &self,
        storage: &CpuStorage,
        layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (batch, channels, ..) = layout.shape().dims5()?;
        let x = contiguous_f32(storage, layout, "unfold3d")?;
        let out = self.0.output().map_err(candle_core::Error::wrap)?;
        let rows = batch * out.iter().product::<usize>();
        let cols = channels * self.0.kernel.iter().product::<usize>();
        let mut columns = vec![0f32; rows * cols];
        self.0
            .visit(batch, channels, |column, voxel| columns[column] = x[voxel]);
        Ok((CpuStorage::F32(columns), Shape::from((rows, cols))))
    }

    fn bwd(&self, x: &Tensor, _: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let fold = Fold {
            windows: self.0,
            shape: x.shape().clone(),
        };
        Ok(Some(grad.contiguous()?.apply_op1_no_bwd(&fold)?))
    }
}

/// The adjoint of [`Unfold`]: the windows' gradient summed back onto the voxels they read.
struct Fold {
    windows: Windows,
    shape: Shape,
}

impl CustomOp1 for Fold {
    fn name(&self) -> &'static str {
        "subdiff-fold3d"
    }

    fn cpu_fwd(
        &self,
        storage: &CpuStorage,
        layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let columns = contiguous_f32(storage, layout, "fold3d")?;
        let (batch, channels, ..) = self.shape.dims5()?;
        let mut x = vec![0f32; self.shape.elem_count()];
        self.windows
            .visit(batch, channels, |column, voxel| x[voxel] += columns[column]);
        Ok((CpuStorage::F32(x), self.shape.clone()))
    }
}
