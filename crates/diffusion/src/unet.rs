//! The temporal U-Net ε_θ(τₖ, k | global, local) of the paper's Method section (after Janner
//! et al.'s Diffuser): 1-D convolutions over the subgoal index, residual blocks of
//! Conv1d–GroupNorm–Mish with FiLM from the time embedding and the global conditioning, and
//! resampling by interpolation matrices, so that one model serves every chain length M ≥ 2
//! (the hierarchy 2, 3, 5, 7, 9, 17 included: a level of length L goes down to ⌈L/2⌉ and
//! back up to exactly L).
//!
//! Shapes: the chain `x` is `[B, D, M]` (D = K × 3 state coordinates as channels), the
//! diffusion step `k` is `[B]`, the global conditioning `[B, G]` (o_cur, o_G, an optional
//! scene feature), the per-position conditioning `[B, C_l, M]` (the previous level's encoded
//! and interpolated chain); the output is ε̂, `[B, D, M]`.

use candle_core::{D, Tensor};
use serde::{Deserialize, Serialize};
use subdiff_nn::{Params, conv1d as convolve, group_norm as normalize, mish};

use crate::error::{DiffusionError, Result};
use crate::interpolation::{even_positions, interpolation_matrix};

/// The network's shape; the defaults are the project's anchor net.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UnetConfig {
    /// D, channels of a state (K × 3 = 30).
    pub state_dim: usize,
    /// C_l, per-position conditioning channels (0: none).
    pub local_dim: usize,
    /// G, global conditioning features (o_cur and o_G: 60, plus a scene feature).
    pub global_dim: usize,
    /// Channels of the first level (32).
    pub dim: usize,
    /// Channel multipliers per level ((1, 2, 4)).
    pub dim_mults: Vec<usize>,
    /// Convolution kernel (5).
    pub kernel: usize,
    /// GroupNorm groups (8); every level's channels must be a multiple.
    pub groups: usize,
}

impl Default for UnetConfig {
    fn default() -> Self {
        Self {
            state_dim: 30,
            local_dim: 32,
            global_dim: 60,
            dim: 32,
            dim_mults: vec![1, 2, 4],
            kernel: 5,
            groups: 8,
        }
    }
}

impl UnetConfig {
    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        let fail = |m: String| Err(DiffusionError::Config(m));
        if self.state_dim == 0 || self.dim == 0 || self.dim_mults.is_empty() || self.groups == 0 {
            return fail("state_dim, dim, dim_mults and groups must be non-zero".into());
        }
        if self.kernel.is_multiple_of(2) {
            return fail(format!("kernel must be odd, got {}", self.kernel));
        }
        if let Some(m) = self
            .dim_mults
            .iter()
            .find(|&&m| m == 0 || !(self.dim * m).is_multiple_of(self.groups))
        {
            return fail(format!(
                "level channels {} are not a positive multiple of {} groups",
                self.dim * m,
                self.groups
            ));
        }
        if !self.dim.is_multiple_of(2) {
            return fail("dim must be even (the sinusoidal embedding)".into());
        }
        Ok(())
    }
}

/// Conv1d + GroupNorm + Mish.
struct ConvBlock {
    conv: Conv1d,
    norm: GroupNorm,
}

impl ConvBlock {
    fn new(
        params: &mut Params,
        name: &str,
        inputs: usize,
        outputs: usize,
        kernel: usize,
        groups: usize,
    ) -> Result<Self> {
        Ok(Self {
            conv: conv1d(params, &format!("{name}.conv"), inputs, outputs, kernel)?,
            norm: group_norm(params, &format!("{name}.norm"), outputs, groups)?,
        })
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        Ok(mish(&self.norm.forward(&self.conv.forward(x)?)?)?)
    }
}

/// Two conv blocks with FiLM (scale, shift from the conditioning vector) between them, and a
/// residual path (a 1×1 convolution when the channels change).
struct ResidualBlock {
    first: ConvBlock,
    second: ConvBlock,
    film: (Tensor, Tensor),
    skip: Option<Conv1d>,
}

impl ResidualBlock {
    fn new(
        params: &mut Params,
        name: &str,
        inputs: usize,
        outputs: usize,
        cond: usize,
        config: &UnetConfig,
    ) -> Result<Self> {
        let (k, g) = (config.kernel, config.groups);
        Ok(Self {
            first: ConvBlock::new(params, &format!("{name}.first"), inputs, outputs, k, g)?,
            second: ConvBlock::new(params, &format!("{name}.second"), outputs, outputs, k, g)?,
            film: params.linear(&format!("{name}.film"), cond, 2 * outputs)?,
            skip: (inputs != outputs)
                .then(|| conv1d(params, &format!("{name}.skip"), inputs, outputs, 1))
                .transpose()?,
        })
    }

    fn forward(&self, x: &Tensor, cond: &Tensor) -> Result<Tensor> {
        let h = self.first.forward(x)?;
        let film = mish(cond)?
            .matmul(&self.film.0.t()?)?
            .broadcast_add(&self.film.1)?;
        let channels = h.dim(1)?;
        let scale = film.narrow(1, 0, channels)?.unsqueeze(2)?;
        let shift = film.narrow(1, channels, channels)?.unsqueeze(2)?;
        let h = (h.broadcast_mul(&(scale + 1.0)?)?.broadcast_add(&shift))?;
        let h = self.second.forward(&h)?;
        let residual = match &self.skip {
            Some(conv) => conv.forward(x)?,
            None => x.clone(),
        };
        Ok((h + residual)?)
    }
}

/// The temporal U-Net.
pub struct TemporalUnet {
    config: UnetConfig,
    params: Params,
    time_mlp: [(Tensor, Tensor); 2],
    down: Vec<[ResidualBlock; 2]>,
    middle: [ResidualBlock; 2],
    up: Vec<[ResidualBlock; 2]>,
    head: (ConvBlock, Conv1d),
}

impl TemporalUnet {
    /// A network with its parameters drawn from `params`' seeded stream.
    pub fn new(config: &UnetConfig, mut params: Params) -> Result<Self> {
        config.validate()?;
        let dim = config.dim;
        let cond = dim + config.global_dim;
        let time_mlp = [
            params.linear("time.0", dim, 4 * dim)?,
            params.linear("time.1", 4 * dim, dim)?,
        ];
        let widths: Vec<usize> = config.dim_mults.iter().map(|m| dim * m).collect();
        let mut down = Vec::new();
        let mut channels = config.state_dim + config.local_dim;
        for (i, &w) in widths.iter().enumerate() {
            down.push([
                ResidualBlock::new(
                    &mut params,
                    &format!("down{i}.0"),
                    channels,
                    w,
                    cond,
                    config,
                )?,
                ResidualBlock::new(&mut params, &format!("down{i}.1"), w, w, cond, config)?,
            ]);
            channels = w;
        }
        let middle = [
            ResidualBlock::new(&mut params, "middle.0", channels, channels, cond, config)?,
            ResidualBlock::new(&mut params, "middle.1", channels, channels, cond, config)?,
        ];
        let mut up = Vec::new();
        for (i, &w) in widths.iter().enumerate().rev() {
            up.push([
                ResidualBlock::new(
                    &mut params,
                    &format!("up{i}.0"),
                    channels + w,
                    w,
                    cond,
                    config,
                )?,
                ResidualBlock::new(&mut params, &format!("up{i}.1"), w, w, cond, config)?,
            ]);
            channels = w;
        }
        let head = (
            ConvBlock::new(
                &mut params,
                "head.block",
                dim,
                dim,
                config.kernel,
                config.groups,
            )?,
            conv1d(&mut params, "head.out", dim, config.state_dim, 1)?,
        );
        Ok(Self {
            config: config.clone(),
            params,
            time_mlp,
            down,
            middle,
            up,
            head,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &UnetConfig {
        &self.config
    }

    /// The trainable parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// ε̂ `[B, D, M]` for the noisy chains `x` `[B, D, M]` at diffusion steps `k` `[B]`
    /// (f32), with `global` `[B, G]` and `local` `[B, C_l, M]` (None when C_l = 0).
    pub fn forward(
        &self,
        x: &Tensor,
        k: &Tensor,
        global: &Tensor,
        local: Option<&Tensor>,
    ) -> Result<Tensor> {
        let (batch, channels, length) = x.dims3()?;
        if channels != self.config.state_dim || length < 2 {
            return Err(DiffusionError::Shape(format!(
                "chains must be [B, {}, M >= 2], got {:?}",
                self.config.state_dim,
                x.dims()
            )));
        }
        let mut h = match (local, self.config.local_dim) {
            (Some(local), c) if c > 0 && local.dims() == [batch, c, length] => {
                Tensor::cat(&[x, local], 1)?
            }
            (None, 0) => x.clone(),
            (local, c) => {
                return Err(DiffusionError::Shape(format!(
                    "local conditioning must be [{batch}, {c}, {length}], got {:?}",
                    local.map(Tensor::dims)
                )));
            }
        };
        let t = sinusoidal_embedding(k, self.config.dim)?;
        let t = mish(
            &t.matmul(&self.time_mlp[0].0.t()?)?
                .broadcast_add(&self.time_mlp[0].1)?,
        )?;
        let t = t
            .matmul(&self.time_mlp[1].0.t()?)?
            .broadcast_add(&self.time_mlp[1].1)?;
        let cond = Tensor::cat(&[&t, global], 1)?;

        let mut skips = Vec::new();
        let last = self.down.len() - 1;
        for (i, [a, b]) in self.down.iter().enumerate() {
            h = b.forward(&a.forward(&h, &cond)?, &cond)?;
            skips.push(h.clone());
            if i < last {
                h = resample(&h, h.dim(2)?.div_ceil(2))?;
            }
        }
        for block in &self.middle {
            h = block.forward(&h, &cond)?;
        }
        for [a, b] in &self.up {
            let skip = skips.pop().expect("one skip per level");
            if h.dim(2)? != skip.dim(2)? {
                h = resample(&h, skip.dim(2)?)?;
            }
            h = b.forward(&a.forward(&Tensor::cat(&[&h, &skip], 1)?, &cond)?, &cond)?;
        }
        self.head.1.forward(&self.head.0.forward(&h)?)
    }
}

/// `x` `[B, C, L]` linearly resampled along L to `length` evenly spaced positions.
pub fn resample(x: &Tensor, length: usize) -> Result<Tensor> {
    let from = x.dim(D::Minus1)?;
    let matrix = interpolation_matrix(&even_positions(from), &even_positions(length));
    let r = Tensor::from_vec(matrix, (length, from), x.device())?;
    Ok(x.broadcast_matmul(&r.t()?)?)
}

/// The sinusoidal embedding `[B, dim]` of the steps `k` `[B]`: sin and cos of k·10000^(−i/(h−1)).
pub fn sinusoidal_embedding(k: &Tensor, dim: usize) -> Result<Tensor> {
    let half = dim / 2;
    let scale = (10000f64).ln() / (half.max(2) - 1) as f64;
    let freqs: Vec<f32> = (0..half)
        .map(|i| (-(i as f64) * scale).exp() as f32)
        .collect();
    let freqs = Tensor::new(freqs.as_slice(), k.device())?.unsqueeze(0)?;
    let angles = k.unsqueeze(1)?.broadcast_mul(&freqs)?;
    Ok(Tensor::cat(&[angles.sin()?, angles.cos()?], 1)?)
}

/// A "same" 1-D convolution (odd kernel, padding k/2) through [`subdiff_nn::conv1d`].
struct Conv1d {
    weight: Tensor,
    bias: Tensor,
}

impl Conv1d {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        Ok(convolve(
            x,
            &self.weight,
            Some(&self.bias),
            self.weight.dim(2)? / 2,
        )?)
    }
}

fn conv1d(
    params: &mut Params,
    name: &str,
    inputs: usize,
    outputs: usize,
    kernel: usize,
) -> Result<Conv1d> {
    let bound = 1.0 / ((inputs * kernel) as f64).sqrt();
    let weight = params.uniform(&format!("{name}.weight"), &[outputs, inputs, kernel], bound)?;
    let bias = params.uniform(&format!("{name}.bias"), &[outputs], bound)?;
    Ok(Conv1d { weight, bias })
}

/// GroupNorm with a learnt affine map, through [`subdiff_nn::group_norm`].
struct GroupNorm {
    weight: Tensor,
    bias: Tensor,
    groups: usize,
}

impl GroupNorm {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        Ok(normalize(x, &self.weight, &self.bias, self.groups, 1e-5)?)
    }
}

fn group_norm(
    params: &mut Params,
    name: &str,
    channels: usize,
    groups: usize,
) -> Result<GroupNorm> {
    Ok(GroupNorm {
        weight: params.constant(&format!("{name}.weight"), &[channels], 1.0)?,
        bias: params.constant(&format!("{name}.bias"), &[channels], 0.0)?,
        groups,
    })
}
