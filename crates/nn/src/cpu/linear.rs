//! A linear layer y = x Wᵀ + b on rows, the weight `[out, in]` read in place.

use super::gemm::{View, matmul};
use super::{add_rows, sum_rows};

/// The shape of a linear layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Linear {
    /// Input features.
    pub inputs: usize,
    /// Output features.
    pub outputs: usize,
}

impl Linear {
    /// `y = x Wᵀ + b` for `x` `[rows, in]`, `y` `[rows, out]`.
    pub fn forward(&self, x: &[f32], weight: &[f32], bias: &[f32], y: &mut [f32]) {
        let rows = x.len() / self.inputs.max(1);
        matmul(
            y,
            View::row_major(x, rows, self.inputs),
            self.weight_t(weight),
            false,
        );
        add_rows(y, bias);
    }

    /// Adds the gradients of the weight, the bias and (when asked) the input for `dy`.
    pub fn backward(
        &self,
        x: &[f32],
        weight: &[f32],
        dy: &[f32],
        dweight: &mut [f32],
        dbias: &mut [f32],
        dx: Option<&mut [f32]>,
    ) {
        let rows = dy.len() / self.outputs.max(1);
        let dy_view = View::row_major(dy, rows, self.outputs);
        matmul(
            dweight,
            dy_view.t(),
            View::row_major(x, rows, self.inputs),
            true,
        );
        sum_rows(dy, dbias);
        if let Some(dx) = dx {
            matmul(dx, dy_view, self.weight_t(weight).t(), true);
        }
    }

    fn weight_t<'a>(&self, weight: &'a [f32]) -> View<'a> {
        View::row_major(weight, self.outputs, self.inputs).t()
    }
}
