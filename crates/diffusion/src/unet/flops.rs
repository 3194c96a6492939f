//! The floating-point operations of one training step of the U-Net, counted from its layer
//! shapes: the yardstick for the step's achieved rate against the machine's GEMM rate
//! (docs/benchmarks.md).
//!
//! The count is the matrix products': every convolution and linear layer, a multiply-add
//! counted as 2. The element-wise work (GroupNorm, Mish, FiLM, the resamplings, biases) is
//! left out, as in the usual model-FLOPs convention (it is not counted here; the profile in
//! docs/benchmarks.md gives its share of the time).

use super::layers::{Convolution, Dense, Residual};
use super::program::Program;

/// The floating-point operations of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepFlops {
    /// The forward pass's matrix products.
    pub forward: f64,
    /// The backward pass's: for each layer, the input's gradient and the weight's, each as many
    /// as its forward product (the chains' gradient included, which the op computes too).
    pub backward: f64,
    /// AdamW's update, [`ADAMW_FLOPS`] a parameter.
    pub optimiser: f64,
}

impl StepFlops {
    /// The whole step.
    pub fn total(&self) -> f64 {
        self.forward + self.backward + self.optimiser
    }
}

/// AdamW's operations per parameter (`subdiff_nn::AdamW`'s update: 3 for the first moment, 4
/// for the second, 5 for the bias-corrected step, 3 for the decayed parameter).
pub const ADAMW_FLOPS: f64 = 15.0;

fn dense(layer: &Dense, rows: usize) -> f64 {
    2.0 * (rows * layer.shape.inputs * layer.shape.outputs) as f64
}

fn conv(layer: &Convolution, rows: usize) -> f64 {
    let shape = &layer.shape;
    2.0 * (rows * shape.inputs * shape.kernel * shape.outputs) as f64
}

/// A residual block's products on `samples` chains of `length` positions.
fn residual(block: &Residual, samples: usize, length: usize) -> f64 {
    let rows = samples * length;
    conv(&block.first.conv, rows)
        + conv(&block.second.conv, rows)
        + dense(&block.film, samples)
        + block.skip.as_ref().map_or(0.0, |skip| conv(skip, rows))
}

impl Program {
    /// The forward pass's matrix products on `samples` chains of `length` positions, level by
    /// level as [`Program::forward`] walks them.
    pub fn forward_flops(&self, samples: usize, length: usize) -> f64 {
        let mut flops = self.time.iter().map(|d| dense(d, samples)).sum::<f64>();
        let mut lengths = Vec::new();
        let mut level_length = length;
        for (i, pair) in self.down.iter().enumerate() {
            flops += pair
                .iter()
                .map(|b| residual(b, samples, level_length))
                .sum::<f64>();
            lengths.push(level_length);
            if i + 1 < self.down.len() {
                level_length = level_length.div_ceil(2);
            }
        }
        flops += self
            .middle
            .iter()
            .map(|b| residual(b, samples, level_length))
            .sum::<f64>();
        for (pair, &skip_length) in self.up.iter().zip(lengths.iter().rev()) {
            flops += pair
                .iter()
                .map(|b| residual(b, samples, skip_length))
                .sum::<f64>();
        }
        let rows = samples * length;
        flops + conv(&self.head.0.conv, rows) + conv(&self.head.1, rows)
    }
}
