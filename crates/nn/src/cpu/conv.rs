//! A 1-D convolution (stride 1) on channels-last sequences: the windows are unfolded into a
//! `[rows, in · kernel]` matrix (im2col) and multiplied by the weight `[out, in, kernel]` read in
//! place as `[out, in · kernel]`, one GEMM over every position of every sample.

use super::linear::Linear;

/// The shape of a 1-D convolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Conv1d {
    /// Input channels.
    pub inputs: usize,
    /// Output channels.
    pub outputs: usize,
    /// Taps.
    pub kernel: usize,
    /// Zeros added at both ends of each sequence.
    pub padding: usize,
}

impl Conv1d {
    /// A "same" convolution: odd `kernel`, padding kernel / 2.
    pub fn same(inputs: usize, outputs: usize, kernel: usize) -> Self {
        Self {
            inputs,
            outputs,
            kernel,
            padding: kernel / 2,
        }
    }

    /// The output length of a sequence of `length`.
    pub fn output_length(&self, length: usize) -> usize {
        (length + 2 * self.padding + 1).saturating_sub(self.kernel)
    }

    /// The windows of `x` `[samples · length, in]`: `[samples · out_length, in · kernel]`, column
    /// c · kernel + j of row (s, t) holding x[s, t + j − padding, c] (zero outside).
    pub fn unfold(&self, x: &[f32], length: usize) -> Vec<f32> {
        let (c_in, k) = (self.inputs, self.kernel);
        let out = self.output_length(length);
        let samples = x.len() / (length * c_in).max(1);
        let mut columns = vec![0f32; samples * out * c_in * k];
        for (s, rows) in columns
            .chunks_exact_mut((out * c_in * k).max(1))
            .enumerate()
        {
            for (t, row) in rows.chunks_exact_mut(c_in * k).enumerate() {
                for j in 0..k {
                    let Some(source) = self.source(t, j, length) else {
                        continue;
                    };
                    let x = &x[(s * length + source) * c_in..][..c_in];
                    for (c, &v) in x.iter().enumerate() {
                        row[c * k + j] = v;
                    }
                }
            }
        }
        columns
    }

    /// The adjoint of [`Conv1d::unfold`]: adds each column's gradient to the input position it
    /// read, `dx` `[samples · length, in]`.
    pub fn fold(&self, columns: &[f32], length: usize, dx: &mut [f32]) {
        let (c_in, k) = (self.inputs, self.kernel);
        let out = self.output_length(length);
        for (s, rows) in columns.chunks_exact((out * c_in * k).max(1)).enumerate() {
            for (t, row) in rows.chunks_exact(c_in * k).enumerate() {
                for j in 0..k {
                    let Some(source) = self.source(t, j, length) else {
                        continue;
                    };
                    let dx = &mut dx[(s * length + source) * c_in..][..c_in];
                    for (c, d) in dx.iter_mut().enumerate() {
                        *d += row[c * k + j];
                    }
                }
            }
        }
    }

    /// `y = windows · Wᵀ + b`, `y` `[rows, out]`, from [`Conv1d::unfold`]'s `columns`.
    pub fn forward(&self, columns: &[f32], weight: &[f32], bias: &[f32], y: &mut [f32]) {
        self.as_linear().forward(columns, weight, bias, y);
    }

    /// Adds the gradients of the weight, the bias and (when asked) the windows for `dy`; fold
    /// the windows' gradient to get the input's.
    pub fn backward(
        &self,
        columns: &[f32],
        weight: &[f32],
        dy: &[f32],
        dweight: &mut [f32],
        dbias: &mut [f32],
        dcolumns: Option<&mut [f32]>,
    ) {
        self.as_linear()
            .backward(columns, weight, dy, dweight, dbias, dcolumns);
    }

    /// The convolution seen by its windows: a linear layer of `in · kernel` inputs.
    fn as_linear(&self) -> Linear {
        Linear {
            inputs: self.inputs * self.kernel,
            outputs: self.outputs,
        }
    }

    /// The input position read by output position `t`, tap `j`, if inside.
    fn source(&self, t: usize, j: usize, length: usize) -> Option<usize> {
        (t + j).checked_sub(self.padding).filter(|&s| s < length)
    }
}
