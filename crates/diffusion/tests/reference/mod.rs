//! The U-Net composed of candle ops (the project's implementation before the network became
//! one op with a hand-written backward pass), reading the parameters of a `TemporalUnet` by
//! name: the reference its forward values and gradients are checked against.

use candle_core::{D, Tensor};
use subdiff_diffusion::{TemporalUnet, even_positions, interpolation_matrix};
use subdiff_nn::{conv1d, group_norm, mish};

struct Net<'a> {
    unet: &'a TemporalUnet,
}

impl Net<'_> {
    fn p(&self, name: &str) -> Tensor {
        let var = self.unet.params().get(name);
        var.unwrap_or_else(|| panic!("no parameter {name}"))
            .as_tensor()
            .clone()
    }

    fn linear(&self, name: &str, x: &Tensor) -> Tensor {
        let w = self.p(&format!("{name}.weight"));
        x.matmul(&w.t().unwrap())
            .unwrap()
            .broadcast_add(&self.p(&format!("{name}.bias")))
            .unwrap()
    }

    fn conv(&self, name: &str, x: &Tensor) -> Tensor {
        let w = self.p(&format!("{name}.weight"));
        let padding = w.dim(2).unwrap() / 2;
        conv1d(x, &w, Some(&self.p(&format!("{name}.bias"))), padding).unwrap()
    }

    fn block(&self, name: &str, x: &Tensor) -> Tensor {
        let z = self.conv(&format!("{name}.conv"), x);
        let groups = self.unet.config().groups;
        let y = group_norm(
            &z,
            &self.p(&format!("{name}.norm.weight")),
            &self.p(&format!("{name}.norm.bias")),
            groups,
            1e-5,
        )
        .unwrap();
        mish(&y).unwrap()
    }

    fn residual(&self, name: &str, x: &Tensor, cond: &Tensor) -> Tensor {
        let h = self.block(&format!("{name}.first"), x);
        let film = self.linear(&format!("{name}.film"), &mish(cond).unwrap());
        let channels = h.dim(1).unwrap();
        let scale = film.narrow(1, 0, channels).unwrap().unsqueeze(2).unwrap();
        let shift = film
            .narrow(1, channels, channels)
            .unwrap()
            .unsqueeze(2)
            .unwrap();
        let h = h
            .broadcast_mul(&(scale + 1.0).unwrap())
            .unwrap()
            .broadcast_add(&shift)
            .unwrap();
        let h = self.block(&format!("{name}.second"), &h);
        let residual = match self.unet.params().get(&format!("{name}.skip.weight")) {
            Some(_) => self.conv(&format!("{name}.skip"), x),
            None => x.clone(),
        };
        (h + residual).unwrap()
    }
}

/// `x` `[B, C, L]` linearly resampled along L to `length` evenly spaced positions.
pub fn resample(x: &Tensor, length: usize) -> Tensor {
    let from = x.dim(D::Minus1).unwrap();
    let matrix = interpolation_matrix(&even_positions(from), &even_positions(length));
    let r = Tensor::from_vec(matrix, (length, from), x.device()).unwrap();
    x.broadcast_matmul(&r.t().unwrap()).unwrap()
}

/// ε̂ of the reference composition, the same arguments as `TemporalUnet::forward`.
pub fn forward(
    unet: &TemporalUnet,
    x: &Tensor,
    k: &Tensor,
    global: &Tensor,
    local: Option<&Tensor>,
) -> Tensor {
    let net = Net { unet };
    let config = unet.config();
    let mut h = match local {
        Some(local) => Tensor::cat(&[x, local], 1).unwrap(),
        None => x.clone(),
    };
    let half = config.dim / 2;
    let scale = (10000f64).ln() / (half.max(2) - 1) as f64;
    let freqs: Vec<f32> = (0..half)
        .map(|i| (-(i as f64) * scale).exp() as f32)
        .collect();
    let freqs = Tensor::new(freqs.as_slice(), k.device())
        .unwrap()
        .unsqueeze(0)
        .unwrap();
    let angles = k.unsqueeze(1).unwrap().broadcast_mul(&freqs).unwrap();
    let t = Tensor::cat(&[angles.sin().unwrap(), angles.cos().unwrap()], 1).unwrap();
    let t = net.linear("time.1", &mish(&net.linear("time.0", &t)).unwrap());
    let cond = Tensor::cat(&[&t, global], 1).unwrap();
    let levels = config.dim_mults.len();
    let mut skips = Vec::new();
    for i in 0..levels {
        h = net.residual(&format!("down{i}.0"), &h, &cond);
        h = net.residual(&format!("down{i}.1"), &h, &cond);
        skips.push(h.clone());
        if i + 1 < levels {
            h = resample(&h, h.dim(2).unwrap().div_ceil(2));
        }
    }
    h = net.residual("middle.0", &h, &cond);
    h = net.residual("middle.1", &h, &cond);
    for i in (0..levels).rev() {
        let skip = skips.pop().unwrap();
        if h.dim(2).unwrap() != skip.dim(2).unwrap() {
            h = resample(&h, skip.dim(2).unwrap());
        }
        h = Tensor::cat(&[&h, &skip], 1).unwrap();
        h = net.residual(&format!("up{i}.0"), &h, &cond);
        h = net.residual(&format!("up{i}.1"), &h, &cond);
    }
    net.conv("head.out", &net.block("head.block", &h))
}
