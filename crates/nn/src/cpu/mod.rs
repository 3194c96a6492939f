//! Layer kernels on plain f32 slices, each a forward pass and a hand-written backward pass, for
//! networks that run outside candle's autograd graph (the diffuser's U-Net runs as one candle
//! op built from these).
//!
//! Conventions:
//! - activations are **channels last**: `[rows, channels]` row-major, a row per position (and
//!   `rows = samples × length` for sequences), so a convolution is one GEMM over every row;
//! - weights keep PyTorch's (and candle's) layouts — a linear layer `[out, in]`, a 1-D
//!   convolution `[out, in, kernel]` — and are read in place through strides;
//! - every backward pass **adds** into its gradient buffers (inputs and parameters), so one
//!   buffer serves a layer used twice and a residual's two branches; callers zero them first.

mod conv;
mod gemm;
mod linear;
mod mish;
mod norm;

pub use crate::kernel::contiguous_f32;
pub use conv::Conv1d;
pub use gemm::{View, matmul};
pub use linear::Linear;
pub use mish::{mish_backward, mish_forward};
pub use norm::{GroupNorm, Statistics};

/// `dst[r, ..] += bias` for every row of `dst` (`[rows, bias.len()]`).
pub fn add_rows(dst: &mut [f32], bias: &[f32]) {
    for row in dst.chunks_exact_mut(bias.len()) {
        for (d, &b) in row.iter_mut().zip(bias) {
            *d += b;
        }
    }
}

/// `sums += Σ_r x[r, ..]`, the gradient of a bias added to every row.
pub fn sum_rows(x: &[f32], sums: &mut [f32]) {
    for row in x.chunks_exact(sums.len()) {
        for (s, &v) in sums.iter_mut().zip(row) {
            *s += v;
        }
    }
}
