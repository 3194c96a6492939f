//! The U-Net's layers over a flat parameter vector: each layer knows where its parameters sit
//! ([`Slot`]s), runs forward on channels-last slices keeping what its backward pass needs (a
//! tape), and adds its gradients into a flat gradient vector of the same layout.

use subdiff_nn::cpu::{Conv1d, GroupNorm, Linear, Statistics, mish_backward, mish_forward};

/// Where one parameter lives: its index among the parameters (their values come as one slice
/// each) and its place in the flat gradient vector.
#[derive(Clone, Copy, Debug)]
pub(super) struct Slot {
    pub index: usize,
    pub offset: usize,
    pub len: usize,
}

/// Every parameter's values, in slot order.
pub(super) type Weights<'a> = [&'a [f32]];

impl Slot {
    fn of<'a>(self, p: &Weights<'a>) -> &'a [f32] {
        p[self.index]
    }
}

/// Two disjoint slots of the gradient vector, mutably.
fn pair(flat: &mut [f32], a: Slot, b: Slot) -> (&mut [f32], &mut [f32]) {
    if a.offset < b.offset {
        let (low, high) = flat.split_at_mut(b.offset);
        (&mut low[a.offset..a.offset + a.len], &mut high[..b.len])
    } else {
        let (low, high) = flat.split_at_mut(a.offset);
        (&mut high[..a.len], &mut low[b.offset..b.offset + b.len])
    }
}

/// A linear layer and its parameters.
pub(super) struct Dense {
    pub shape: Linear,
    pub weight: Slot,
    pub bias: Slot,
}

impl Dense {
    /// `x Wᵀ + b` for `x` `[rows, in]`.
    pub fn forward(&self, p: &Weights, x: &[f32]) -> Vec<f32> {
        let rows = x.len() / self.shape.inputs.max(1);
        let mut y = vec![0f32; rows * self.shape.outputs];
        self.shape
            .forward(x, self.weight.of(p), self.bias.of(p), &mut y);
        y
    }

    /// Adds the parameters' gradients to `g`, and the input's to `dx`.
    pub fn backward(
        &self,
        p: &Weights,
        x: &[f32],
        dy: &[f32],
        g: &mut [f32],
        dx: Option<&mut [f32]>,
    ) {
        let (dw, db) = pair(g, self.weight, self.bias);
        self.shape.backward(x, self.weight.of(p), dy, dw, db, dx);
    }
}

/// A 1-D convolution and its parameters.
pub(super) struct Convolution {
    pub shape: Conv1d,
    pub weight: Slot,
    pub bias: Slot,
}

impl Convolution {
    /// The output `[rows, out]` and the windows (the tape).
    pub fn forward(&self, p: &Weights, x: &[f32], length: usize) -> (Vec<f32>, Vec<f32>) {
        let columns = self.shape.unfold(x, length);
        let rows = columns.len() / (self.shape.inputs * self.shape.kernel).max(1);
        let mut y = vec![0f32; rows * self.shape.outputs];
        self.shape
            .forward(&columns, self.weight.of(p), self.bias.of(p), &mut y);
        (y, columns)
    }

    /// Adds the parameters' gradients to `g` and the input's to `dx`.
    pub fn backward(
        &self,
        p: &Weights,
        columns: &[f32],
        length: usize,
        dy: &[f32],
        g: &mut [f32],
        dx: &mut [f32],
    ) {
        let mut dcolumns = vec![0f32; columns.len()];
        let (dw, db) = pair(g, self.weight, self.bias);
        self.shape
            .backward(columns, self.weight.of(p), dy, dw, db, Some(&mut dcolumns));
        self.shape.fold(&dcolumns, length, dx);
    }
}

/// GroupNorm and its affine parameters.
pub(super) struct Norm {
    pub shape: GroupNorm,
    pub weight: Slot,
    pub bias: Slot,
}

/// Convolution, GroupNorm, Mish.
pub(super) struct ConvBlock {
    pub conv: Convolution,
    pub norm: Norm,
}

/// What [`ConvBlock::backward`] needs: the windows, the convolution's output, its group
/// statistics and the normalised values Mish was applied to.
pub(super) struct ConvBlockTape {
    columns: Vec<f32>,
    z: Vec<f32>,
    stats: Vec<Statistics>,
    y: Vec<f32>,
}

impl ConvBlock {
    pub fn forward(&self, p: &Weights, x: &[f32], length: usize) -> (Vec<f32>, ConvBlockTape) {
        let (z, columns) = self.conv.forward(p, x, length);
        let mut y = vec![0f32; z.len()];
        let stats = self.norm.shape.forward(
            &z,
            length,
            self.norm.weight.of(p),
            self.norm.bias.of(p),
            &mut y,
        );
        let mut a = vec![0f32; y.len()];
        mish_forward(&y, &mut a);
        let tape = ConvBlockTape {
            columns,
            z,
            stats,
            y,
        };
        (a, tape)
    }

    pub fn backward(
        &self,
        p: &Weights,
        tape: &ConvBlockTape,
        length: usize,
        da: &[f32],
        g: &mut [f32],
        dx: &mut [f32],
    ) {
        let mut dy = vec![0f32; da.len()];
        mish_backward(&tape.y, da, &mut dy);
        let mut dz = vec![0f32; da.len()];
        let (dgamma, dbeta) = pair(g, self.norm.weight, self.norm.bias);
        self.norm.shape.backward(
            &tape.z,
            length,
            self.norm.weight.of(p),
            &tape.stats,
            &dy,
            &mut dz,
            dgamma,
            dbeta,
        );
        self.conv.backward(p, &tape.columns, length, &dz, g, dx);
    }
}

/// Two conv blocks with FiLM (scale and shift from the conditioning) between them, and a
/// residual path, a 1×1 convolution when the channels change.
pub(super) struct Residual {
    pub first: ConvBlock,
    pub second: ConvBlock,
    pub film: Dense,
    pub skip: Option<Convolution>,
}

pub(super) struct ResidualTape {
    first: ConvBlockTape,
    second: ConvBlockTape,
    h: Vec<f32>,
    film: Vec<f32>,
    skip: Option<Vec<f32>>,
}

impl Residual {
    /// The block's output for `x` `[n · length, in]` and the Mish of the conditioning
    /// `cond` `[n, cond]`.
    pub fn forward(
        &self,
        p: &Weights,
        x: &[f32],
        length: usize,
        cond: &[f32],
    ) -> (Vec<f32>, ResidualTape) {
        let (h, first) = self.first.forward(p, x, length);
        let film = self.film.forward(p, cond);
        let channels = self.film.shape.outputs / 2;
        let mut modulated = vec![0f32; h.len()];
        for ((out, h), film) in modulated
            .chunks_exact_mut(length * channels)
            .zip(h.chunks_exact(length * channels))
            .zip(film.chunks_exact(2 * channels))
        {
            let (scale, shift) = film.split_at(channels);
            for (out, h) in out.chunks_exact_mut(channels).zip(h.chunks_exact(channels)) {
                for c in 0..channels {
                    out[c] = h[c] * (scale[c] + 1.0) + shift[c];
                }
            }
        }
        let (mut out, second) = self.second.forward(p, &modulated, length);
        let skip = match &self.skip {
            Some(conv) => {
                let (r, columns) = conv.forward(p, x, length);
                add(&mut out, &r);
                Some(columns)
            }
            None => {
                add(&mut out, x);
                None
            }
        };
        let tape = ResidualTape {
            first,
            second,
            h,
            film,
            skip,
        };
        (out, tape)
    }

    /// Adds the parameters' gradients to `g`, the input's to `dx` and the conditioning's to
    /// `dcond`.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &self,
        p: &Weights,
        tape: &ResidualTape,
        length: usize,
        cond: &[f32],
        dout: &[f32],
        g: &mut [f32],
        dx: &mut [f32],
        dcond: &mut [f32],
    ) {
        let channels = self.film.shape.outputs / 2;
        let mut dmodulated = vec![0f32; dout.len()];
        self.second
            .backward(p, &tape.second, length, dout, g, &mut dmodulated);
        let mut dh = vec![0f32; dout.len()];
        let mut dfilm = vec![0f32; tape.film.len()];
        for (((dh, dm), h), (film, dfilm)) in dh
            .chunks_exact_mut(length * channels)
            .zip(dmodulated.chunks_exact(length * channels))
            .zip(tape.h.chunks_exact(length * channels))
            .zip(
                tape.film
                    .chunks_exact(2 * channels)
                    .zip(dfilm.chunks_exact_mut(2 * channels)),
            )
        {
            let scale = &film[..channels];
            let (dscale, dshift) = dfilm.split_at_mut(channels);
            for ((dh, dm), h) in dh
                .chunks_exact_mut(channels)
                .zip(dm.chunks_exact(channels))
                .zip(h.chunks_exact(channels))
            {
                for c in 0..channels {
                    dh[c] = dm[c] * (scale[c] + 1.0);
                    dscale[c] += dm[c] * h[c];
                    dshift[c] += dm[c];
                }
            }
        }
        self.film.backward(p, cond, &dfilm, g, Some(dcond));
        self.first.backward(p, &tape.first, length, &dh, g, dx);
        match (&self.skip, &tape.skip) {
            (Some(conv), Some(columns)) => conv.backward(p, columns, length, dout, g, dx),
            _ => add(dx, dout),
        }
    }
}

/// `a += b`.
pub(super) fn add(a: &mut [f32], b: &[f32]) {
    for (a, &b) in a.iter_mut().zip(b) {
        *a += b;
    }
}

/// Mish of `x`, as a new buffer.
pub(super) fn mish(x: &[f32]) -> Vec<f32> {
    let mut y = vec![0f32; x.len()];
    mish_forward(x, &mut y);
    y
}
