//! The whole U-Net, forward and backward, on one chunk of samples: channels-first chains in,
//! channels-last inside, channels-first out. Every sample is independent of the others, so a
//! batch runs as chunks in parallel (see `op.rs`).

use subdiff_nn::cpu::mish_backward;

use super::layers::{
    ConvBlock, ConvBlockTape, Convolution, Dense, Residual, ResidualTape, Weights, add, mish,
};
use crate::interpolation::{even_positions, interpolation_matrix};

/// The network's layers; parameters are slots of one flat vector.
pub(super) struct Program {
    pub state_dim: usize,
    pub inputs: usize,
    pub global_dim: usize,
    pub dim: usize,
    pub time: [Dense; 2],
    pub down: Vec<[Residual; 2]>,
    pub middle: [Residual; 2],
    pub up: Vec<[Residual; 2]>,
    pub head: (ConvBlock, Convolution),
    /// Every parameter's size, in slot order.
    pub sizes: Vec<usize>,
}

/// What [`Program::backward`] needs of a forward pass.
pub(super) struct Tape {
    samples: usize,
    length: usize,
    embedding: Vec<f32>,
    time_hidden: Vec<f32>,
    time_activation: Vec<f32>,
    cond: Vec<f32>,
    cond_activation: Vec<f32>,
    /// Per down level: its length and its two blocks' tapes.
    down: Vec<(usize, [ResidualTape; 2])>,
    middle: [ResidualTape; 2],
    /// Per up level: the length it came in with, its length, its blocks' tapes.
    up: Vec<(usize, usize, [ResidualTape; 2])>,
    head: (ConvBlockTape, Vec<f32>),
}

/// The gradients of one chunk's inputs.
pub(super) struct InputGradients {
    /// `[n, inputs, M]`, channels first.
    pub chains: Vec<f32>,
    /// `[n, G]`.
    pub global: Vec<f32>,
}

impl Program {
    /// The parameters' values, one slice each, from the flat vector.
    pub fn weights<'a>(&self, flat: &'a [f32]) -> Vec<&'a [f32]> {
        let mut rest = flat;
        self.sizes
            .iter()
            .map(|&n| {
                let (head, tail) = rest.split_at(n);
                rest = tail;
                head
            })
            .collect()
    }

    /// ε̂ `[n, D, M]` for the chains `x` `[n, inputs, M]` (channels first), `global` `[n, G]`
    /// and the diffusion steps, with the tape of the pass.
    pub fn forward(
        &self,
        p: &Weights,
        x: &[f32],
        global: &[f32],
        steps: &[f32],
        length: usize,
    ) -> (Vec<f32>, Tape) {
        let samples = steps.len();
        let embedding = sinusoidal(steps, self.dim);
        let time_hidden = self.time[0].forward(p, &embedding);
        let time_activation = mish(&time_hidden);
        let t = self.time[1].forward(p, &time_activation);
        let cond = concat(&t, self.dim, global, self.global_dim);
        let cond_activation = mish(&cond);
        let c = &cond_activation;

        let mut h = channels_last(x, self.inputs, length);
        let mut level_length = length;
        let mut skips = Vec::new();
        let mut down = Vec::new();
        for (i, [a, b]) in self.down.iter().enumerate() {
            let (h1, ta) = a.forward(p, &h, level_length, c);
            let (h2, tb) = b.forward(p, &h1, level_length, c);
            down.push((level_length, [ta, tb]));
            if i + 1 < self.down.len() {
                let shorter = level_length.div_ceil(2);
                h = resample(&h2, b.film.shape.outputs / 2, level_length, shorter);
                level_length = shorter;
            } else {
                h = h2.clone();
            }
            skips.push(h2);
        }
        let (h1, ma) = self.middle[0].forward(p, &h, level_length, c);
        let (h2, mb) = self.middle[1].forward(p, &h1, level_length, c);
        h = h2;
        let mut up = Vec::new();
        for [a, b] in &self.up {
            let skip = skips.pop().expect("one skip per level");
            let skip_length = down[skips.len()].0;
            let below = a.first.conv.shape.inputs - b.first.conv.shape.inputs;
            if level_length != skip_length {
                h = resample(&h, below, level_length, skip_length);
            }
            let joined = concat(&h, below, &skip, b.first.conv.shape.inputs);
            let (h1, ta) = a.forward(p, &joined, skip_length, c);
            let (h2, tb) = b.forward(p, &h1, skip_length, c);
            up.push((level_length, skip_length, [ta, tb]));
            level_length = skip_length;
            h = h2;
        }
        let (h, head_block) = self.head.0.forward(p, &h, length);
        let (out, head_columns) = self.head.1.forward(p, &h, length);
        let tape = Tape {
            samples,
            length,
            embedding,
            time_hidden,
            time_activation,
            cond,
            cond_activation,
            down,
            middle: [ma, mb],
            up,
            head: (head_block, head_columns),
        };
        (channels_first(&out, self.state_dim, length), tape)
    }

    /// Adds the parameters' gradients to `g` and returns the inputs' for `dout` `[n, D, M]`.
    pub fn backward(
        &self,
        p: &Weights,
        tape: &Tape,
        dout: &[f32],
        g: &mut [f32],
    ) -> InputGradients {
        let (n, length) = (tape.samples, tape.length);
        let c = &tape.cond_activation;
        let mut dcond = vec![0f32; tape.cond.len()];
        let dout = channels_last(dout, self.state_dim, length);
        let head_channels = self.head.1.shape.inputs;
        let mut dhead = vec![0f32; n * length * head_channels];
        self.head
            .1
            .backward(p, &tape.head.1, length, &dout, g, &mut dhead);
        let mut dh = vec![0f32; n * length * head_channels];
        self.head
            .0
            .backward(p, &tape.head.0, length, &dhead, g, &mut dh);

        // Up levels, last first: each level's input gradient splits into the path below
        // (resampled back to its length) and the skip of the matching down level.
        let mut dskips = Vec::new();
        for ([a, b], (from, len, [ta, tb])) in self.up.iter().zip(&tape.up).rev() {
            let (from, len) = (*from, *len);
            let mut d1 = vec![0f32; dh.len()];
            b.backward(p, tb, len, c, &dh, g, &mut d1, &mut dcond);
            let joined = a.first.conv.shape.inputs;
            let mut djoined = vec![0f32; n * len * joined];
            a.backward(p, ta, len, c, &d1, g, &mut djoined, &mut dcond);
            let skip_channels = b.first.conv.shape.inputs;
            let (dbelow, dskip) = split(&djoined, joined - skip_channels, skip_channels);
            dskips.push(dskip);
            dh = if from != len {
                resample_backward(&dbelow, joined - skip_channels, from, len)
            } else {
                dbelow
            };
        }
        let bottom = tape.down.last().map_or(length, |level| level.0);
        for (block, t) in self.middle.iter().zip(&tape.middle).rev() {
            let mut d = vec![0f32; n * bottom * block.first.conv.shape.inputs];
            block.backward(p, t, bottom, c, &dh, g, &mut d, &mut dcond);
            dh = d;
        }
        let levels = self.down.len();
        for (i, ([a, b], (len, [ta, tb]))) in self.down.iter().zip(&tape.down).enumerate().rev() {
            let len = *len;
            let channels = b.first.conv.shape.inputs;
            let mut dlevel = if i + 1 < levels {
                resample_backward(&dh, channels, len, tape.down[i + 1].0)
            } else {
                dh
            };
            add(
                &mut dlevel,
                &dskips.pop().expect("one skip gradient per level"),
            );
            let mut d1 = vec![0f32; dlevel.len()];
            b.backward(p, tb, len, c, &dlevel, g, &mut d1, &mut dcond);
            let mut d0 = vec![0f32; n * len * a.first.conv.shape.inputs];
            a.backward(p, ta, len, c, &d1, g, &mut d0, &mut dcond);
            dh = d0;
        }

        // The conditioning: Mish, then the time MLP's part and the global part.
        let mut dc = vec![0f32; dcond.len()];
        mish_backward(&tape.cond, &dcond, &mut dc);
        let (dt, dglobal) = split(&dc, self.dim, self.global_dim);
        let mut dactivation = vec![0f32; tape.time_activation.len()];
        self.time[1].backward(p, &tape.time_activation, &dt, g, Some(&mut dactivation));
        let mut dhidden = vec![0f32; tape.time_hidden.len()];
        mish_backward(&tape.time_hidden, &dactivation, &mut dhidden);
        self.time[0].backward(p, &tape.embedding, &dhidden, g, None);
        InputGradients {
            chains: channels_first(&dh, self.inputs, length),
            global: dglobal,
        }
    }
}

/// The sinusoidal embedding `[n, dim]` of the steps: sin and cos of k·10000^(−i/(h−1)).
pub(super) fn sinusoidal(steps: &[f32], dim: usize) -> Vec<f32> {
    let half = dim / 2;
    let scale = (10000f64).ln() / (half.max(2) - 1) as f64;
    let freqs: Vec<f32> = (0..half)
        .map(|i| (-(i as f64) * scale).exp() as f32)
        .collect();
    let mut out = Vec::with_capacity(steps.len() * dim);
    for &k in steps {
        out.extend(freqs.iter().map(|&f| (k * f).sin()));
        out.extend(freqs.iter().map(|&f| (k * f).cos()));
    }
    out
}

/// `[n, C, L]` ↦ `[n · L, C]`.
fn channels_last(x: &[f32], channels: usize, length: usize) -> Vec<f32> {
    transpose_each(x, channels, length)
}

/// `[n · L, C]` ↦ `[n, C, L]`.
fn channels_first(x: &[f32], channels: usize, length: usize) -> Vec<f32> {
    transpose_each(x, length, channels)
}

/// Each `[rows, cols]` block of `x` transposed to `[cols, rows]`.
fn transpose_each(x: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut out = vec![0f32; x.len()];
    for (x, out) in x
        .chunks_exact(rows * cols)
        .zip(out.chunks_exact_mut(rows * cols))
    {
        for r in 0..rows {
            for c in 0..cols {
                out[c * rows + r] = x[r * cols + c];
            }
        }
    }
    out
}

/// Rows of `a` `[rows, ca]` and `b` `[rows, cb]` side by side: `[rows, ca + cb]`.
fn concat(a: &[f32], ca: usize, b: &[f32], cb: usize) -> Vec<f32> {
    let rows = a.len() / ca;
    let mut out = Vec::with_capacity(a.len() + b.len());
    for r in 0..rows {
        out.extend_from_slice(&a[r * ca..][..ca]);
        out.extend_from_slice(&b[r * cb..][..cb]);
    }
    out
}

/// The adjoint of [`concat`]: `[rows, left + right]` ↦ (`[rows, left]`, `[rows, right]`).
fn split(x: &[f32], left: usize, right: usize) -> (Vec<f32>, Vec<f32>) {
    let rows = x.len() / (left + right);
    let (mut a, mut b) = (
        Vec::with_capacity(rows * left),
        Vec::with_capacity(rows * right),
    );
    for row in x.chunks_exact(left + right) {
        a.extend_from_slice(&row[..left]);
        b.extend_from_slice(&row[left..]);
    }
    (a, b)
}

/// `x` `[n · from, channels]` linearly resampled along each sample to `to` evenly spaced
/// positions.
fn resample(x: &[f32], channels: usize, from: usize, to: usize) -> Vec<f32> {
    let r = interpolation_matrix(&even_positions(from), &even_positions(to));
    mix_rows(x, channels, from, to, |o, i| r[o * from + i])
}

/// The adjoint of [`resample`] from `from` to `to`: `dy` `[n · to, channels]` ↦
/// `[n · from, channels]`.
fn resample_backward(dy: &[f32], channels: usize, from: usize, to: usize) -> Vec<f32> {
    let r = interpolation_matrix(&even_positions(from), &even_positions(to));
    mix_rows(dy, channels, to, from, |i, o| r[o * from + i])
}

/// Per sample, output row o = Σ_i weight(o, i) · input row i, for `x` `[n · inputs,
/// channels]` ↦ `[n · outputs, channels]` (inputs added in order; zero weights skipped).
fn mix_rows(
    x: &[f32],
    channels: usize,
    inputs: usize,
    outputs: usize,
    weight: impl Fn(usize, usize) -> f32,
) -> Vec<f32> {
    let samples = x.len() / (inputs * channels).max(1);
    let mut out = vec![0f32; samples * outputs * channels];
    for (x, out) in x
        .chunks_exact(inputs * channels)
        .zip(out.chunks_exact_mut(outputs * channels))
    {
        for (o, out) in out.chunks_exact_mut(channels).enumerate() {
            for (i, x) in x.chunks_exact(channels).enumerate() {
                let w = weight(o, i);
                if w != 0.0 {
                    for (out, &x) in out.iter_mut().zip(x) {
                        *out += w * x;
                    }
                }
            }
        }
    }
    out
}
