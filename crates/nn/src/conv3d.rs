//! A 3-D convolution (any stride, zero padding) as one fused op: candle 0.11 has no `conv3d`.
//! Per sample, the windows are unfolded (im2col over the volume) and multiplied by the weight
//! read in place as `[C_out, C_in·k³]`, the product landing in the output's `[C_out, voxels]`
//! layout with the bias added; the backward pass folds the windows' gradient back (col2im)
//! and sums the weight's and the bias's over fixed chunks of samples, in order, so that the
//! bits do not depend on the thread count. Samples run in parallel on the current rayon pool.

use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};
use rayon::prelude::*;

use crate::cpu::{View, matmul};
use crate::error::{NnError, Result};
use crate::kernel::{contiguous_f32, pack_gradients, unpack_gradients};

/// Samples one task unfolds and multiplies at once, and whose weight and bias gradients it
/// sums (fixed, for the same bits whatever the thread count).
const CHUNK: usize = 8;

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
    let (_, inputs, d, h, w) = x.dims5()?;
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
    windows.output()?;
    let zeros;
    let bias = match bias {
        Some(b) if b.dims() == [outputs] => b.contiguous()?,
        Some(b) => {
            return Err(NnError::Shape(format!(
                "conv3d: a bias of {:?} for {outputs} output channels",
                b.dims()
            )));
        }
        None => {
            zeros = Tensor::zeros(outputs, candle_core::DType::F32, x.device())?;
            zeros
        }
    };
    Ok(x.contiguous()?
        .apply_op3(&weight.contiguous()?, &bias, Conv3d(windows))?)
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

    /// The output positions along an axis of `n` inputs and `outputs` outputs whose tap `k`
    /// reads an input (not padding): o·stride + k − padding in 0..n.
    fn inside(&self, k: usize, n: usize, outputs: usize) -> std::ops::Range<usize> {
        let (s, p) = (self.stride, self.padding);
        let first = p.saturating_sub(k).div_ceil(s);
        let end = if n + p > k {
            ((n - 1 + p - k) / s + 1).min(outputs)
        } else {
            0
        };
        first..end.max(first)
    }

    /// Calls `f(column, voxel, n)` for every run of one sample's unfolded windows, transposed
    /// (`[C·k_d·k_h·k_w, D'·H'·W']`, rows `row_stride` apart), that reads input voxels: elements
    /// column … column + n − 1 read the voxels voxel, voxel + stride, … of the sample's
    /// contiguous `[C, D, H, W]` input. Row ((c·k_d + a)·k_h + e)·k_w + g (the weight's layout)
    /// holds, at column (i·H' + j)·W' + l, the voxel (i·s + a − p, j·s + e − p, l·s + g − p) of
    /// channel c; the rest is padding.
    fn runs(&self, channels: usize, row_stride: usize, mut f: impl FnMut(usize, usize, usize)) {
        let Ok(out) = self.output() else { return };
        let [kd, kh, kw] = self.kernel;
        let [d, h, w] = self.input;
        let (s, p) = (self.stride, self.padding);
        for c in 0..channels {
            for a in 0..kd {
                for e in 0..kh {
                    for g in 0..kw {
                        let row = ((c * kd + a) * kh + e) * kw + g;
                        let ls = self.inside(g, w, out[2]);
                        if ls.is_empty() {
                            continue;
                        }
                        for i in self.inside(a, d, out[0]) {
                            let z = i * s + a - p;
                            for j in self.inside(e, h, out[1]) {
                                let y = j * s + e - p;
                                let column =
                                    row * row_stride + (i * out[1] + j) * out[2] + ls.start;
                                let voxel = ((c * d + z) * h + y) * w + ls.start * s + g - p;
                                f(column, voxel, ls.len());
                            }
                        }
                    }
                }
            }
        }
    }
}

/// The convolution's shapes for one call: channels and voxels per sample.
struct Sizes {
    channels: usize,
    outputs: usize,
    /// Input voxels per channel.
    voxels: usize,
    /// Output voxels per channel.
    out: usize,
    /// Columns of the unfolded windows: C_in · k_d · k_h · k_w.
    columns: usize,
}

impl Windows {
    fn sizes(&self, x: &Layout, weight: &Layout) -> candle_core::Result<Sizes> {
        let (_, channels, ..) = x.shape().dims5()?;
        let outputs = weight.shape().dims()[0];
        let out = self.output().map_err(candle_core::Error::wrap)?;
        Ok(Sizes {
            channels,
            outputs,
            voxels: self.input.iter().product(),
            out: out.iter().product(),
            columns: channels * self.kernel.iter().product::<usize>(),
        })
    }

    /// Where one sample's windows, transposed (`[C·k³, D'·H'·W']`), read the sample's
    /// `[C, D, H, W]` input: a voxel's index per element, [`PADDING`] where it reads padding.
    fn sources(&self, sizes: &Sizes) -> Vec<u32> {
        let mut sources = vec![PADDING; sizes.columns * sizes.out];
        self.runs(sizes.channels, sizes.out, |column, voxel, len| {
            for (k, source) in sources[column..column + len].iter_mut().enumerate() {
                *source = (voxel + k * self.stride) as u32;
            }
        });
        sources
    }
}

/// A window element that reads padding (zero) in [`Windows::sources`].
const PADDING: u32 = u32::MAX;

/// The windows of `n` samples `x` (`[n, C, D, H, W]`) side by side, transposed: `[C·k³,
/// n·D'·H'·W']`, sample s's in columns s·D'·H'·W' onwards, read through `sources`.
fn unfold(x: &[f32], sources: &[u32], sizes: &Sizes) -> Vec<f32> {
    let samples: Vec<&[f32]> = x
        .chunks_exact((sizes.channels * sizes.voxels).max(1))
        .collect();
    let mut columns = Vec::with_capacity(sizes.columns * samples.len() * sizes.out);
    for row in sources.chunks_exact(sizes.out.max(1)) {
        for x in &samples {
            columns.extend(row.iter().map(|&source| match source {
                PADDING => 0.0,
                source => x[source as usize],
            }));
        }
    }
    columns
}

/// The adjoint of [`unfold`]: adds each window element's gradient to the voxel it read, `dx`
/// `[n, C, D, H, W]`.
fn fold(columns: &[f32], sources: &[u32], sizes: &Sizes, dx: &mut [f32]) {
    let n = dx.len() / (sizes.channels * sizes.voxels).max(1);
    for (row, sources) in columns
        .chunks_exact((n * sizes.out).max(1))
        .zip(sources.chunks_exact(sizes.out.max(1)))
    {
        for (part, dx) in row
            .chunks_exact(sizes.out)
            .zip(dx.chunks_exact_mut(sizes.channels * sizes.voxels))
        {
            for (&c, &source) in part.iter().zip(sources) {
                if source != PADDING {
                    dx[source as usize] += c;
                }
            }
        }
    }
}

/// (x, W, b) ↦ y.
struct Conv3d(Windows);

impl CustomOp3 for Conv3d {
    fn name(&self) -> &'static str {
        "subdiff-conv3d"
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
        let x = contiguous_f32(xs, xl, "conv3d")?;
        let weight = contiguous_f32(ws, wl, "conv3d weight")?;
        let bias = contiguous_f32(bs, bl, "conv3d bias")?;
        let sizes = self.0.sizes(xl, wl)?;
        let batch = xl.shape().dims()[0];
        let mut y = vec![0f32; batch * sizes.outputs * sizes.out];
        let w = View::row_major(weight, sizes.outputs, sizes.columns);
        let sources = self.0.sources(&sizes);
        let per_y = sizes.outputs * sizes.out;
        y.par_chunks_mut((CHUNK * per_y).max(1))
            .zip(x.par_chunks((CHUNK * sizes.channels * sizes.voxels).max(1)))
            .for_each(|(y, x)| {
                let n = y.len() / per_y.max(1);
                let columns = unfold(x, &sources, &sizes);
                let windows = View::row_major(&columns, sizes.columns, n * sizes.out);
                // [C_out, n·voxels], then each sample's block to its place, with the bias.
                let mut product = vec![0f32; n * per_y];
                matmul(&mut product, w, windows, false);
                for (o, (row, &b)) in product.chunks_exact(n * sizes.out).zip(bias).enumerate() {
                    for (s, part) in row.chunks_exact(sizes.out).enumerate() {
                        let y = &mut y[s * per_y + o * sizes.out..][..sizes.out];
                        y.iter_mut().zip(part).for_each(|(y, &p)| *y = p + b);
                    }
                }
            });
        let out = self.0.output().map_err(candle_core::Error::wrap)?;
        let shape = Shape::from((batch, sizes.outputs, out[0], out[1], out[2]));
        Ok((CpuStorage::F32(y), shape))
    }

    fn bwd(
        &self,
        x: &Tensor,
        weight: &Tensor,
        bias: &Tensor,
        _: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        // The input's gradient only when it needs one (not for the raw volumes).
        let input = x.track_op();
        let op = Conv3dGrad {
            windows: self.0,
            input,
        };
        let packed = x.apply_op3_no_bwd(weight, &grad.contiguous()?, &op)?;
        let (dx, dw, db) = unpack_gradients(&packed, x, weight, bias)?;
        Ok((dx.filter(|_| input), dw, db))
    }
}

/// (x, W, dy) ↦ [dx, dW, db] flattened in one buffer; dx left zero unless `input`.
struct Conv3dGrad {
    windows: Windows,
    input: bool,
}

impl CustomOp3 for Conv3dGrad {
    fn name(&self) -> &'static str {
        "subdiff-conv3d-grad"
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
        let x = contiguous_f32(xs, xl, "conv3d")?;
        let weight = contiguous_f32(ws, wl, "conv3d weight")?;
        let dy = contiguous_f32(gs, gl, "conv3d gradient")?;
        let sizes = self.windows.sizes(xl, wl)?;
        let (per_x, per_y) = (sizes.channels * sizes.voxels, sizes.outputs * sizes.out);
        let n_w = sizes.outputs * sizes.columns;
        let w = View::row_major(weight, sizes.outputs, sizes.columns);
        let sources = self.windows.sources(&sizes);
        let mut dx = vec![0f32; x.len()];
        // Per chunk of samples: its dx, and its sums of dW and db.
        let sums: Vec<Vec<f32>> = dx
            .par_chunks_mut((CHUNK * per_x).max(1))
            .zip(x.par_chunks((CHUNK * per_x).max(1)))
            .zip(dy.par_chunks((CHUNK * per_y).max(1)))
            .map(|((dx, x), dy)| {
                let n = dy.len() / per_y.max(1);
                // dy as [C_out, n·voxels], the forward product's layout.
                let mut dys = vec![0f32; n * per_y];
                for (s, dy) in dy.chunks_exact(per_y).enumerate() {
                    for (o, dy) in dy.chunks_exact(sizes.out).enumerate() {
                        dys[(o * n + s) * sizes.out..][..sizes.out].copy_from_slice(dy);
                    }
                }
                let dys = View::row_major(&dys, sizes.outputs, n * sizes.out);
                let columns = unfold(x, &sources, &sizes);
                let windows = View::row_major(&columns, sizes.columns, n * sizes.out);
                let mut sums = vec![0f32; n_w + sizes.outputs];
                let (dw, db) = sums.split_at_mut(n_w);
                matmul(dw, dys, windows.t(), false);
                for (d, row) in db.iter_mut().zip(dys.data.chunks_exact(n * sizes.out)) {
                    *d = row.iter().sum::<f32>();
                }
                if self.input {
                    let mut dcolumns = columns;
                    matmul(&mut dcolumns, w.t(), dys, false);
                    fold(&dcolumns, &sources, &sizes, dx);
                }
                sums
            })
            .collect();
        Ok(pack_gradients(dx, &sums))
    }
}
