//! The temporal U-Net ε_θ(τₖ, k | global, local) of the paper's Method section (after Janner
//! et al.'s Diffuser): 1-D convolutions over the subgoal index, residual blocks of
//! Conv1d–GroupNorm–Mish with FiLM from the time embedding and the global conditioning, and
//! resampling by interpolation matrices, so that one model serves every chain length M ≥ 2
//! (the hierarchy 2, 3, 5, 7, 9, 17 included: a level of length L goes down to ⌈L/2⌉ and
//! back up to exactly L).
//!
//! The network runs as one candle op with a hand-written backward pass (`program.rs` over the
//! channels-last kernels of `subdiff_nn::cpu`): candle sees one node whose inputs are the
//! chains, the global conditioning and the parameters concatenated, so gradients reach the
//! conditioning encoders and every named parameter as before.
//!
//! Shapes: the chain `x` is `[B, D, M]` (D = K × 3 state coordinates as channels), the
//! diffusion step `k` is `[B]`, the global conditioning `[B, G]` (o_cur, o_G, an optional
//! scene feature), the per-position conditioning `[B, C_l, M]` (the previous level's encoded
//! and interpolated chain); the output is ε̂, `[B, D, M]`.

mod flops;
mod layers;
mod op;
mod program;

use std::sync::Arc;

use candle_core::Tensor;
use serde::{Deserialize, Serialize};
use subdiff_nn::Params;
use subdiff_nn::cpu::{Conv1d, GroupNorm, Linear};

use crate::error::{DiffusionError, Result};
use layers::{ConvBlock, Convolution, Dense, Norm, Residual, Slot};
use op::UnetOp;
use program::Program;

pub use flops::{ADAMW_FLOPS, StepFlops};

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
    /// The widest a channel count (or state, conditioning or kernel size) may be: far past
    /// the paper's 128, short of an allocation that would end the process.
    pub const MAX_WIDTH: usize = 4096;

    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        let fail = |m: String| Err(DiffusionError::Config(m));
        if self.state_dim == 0 || self.dim == 0 || self.dim_mults.is_empty() || self.groups == 0 {
            return fail("state_dim, dim, dim_mults and groups must be non-zero".into());
        }
        let widest = self
            .dim_mults
            .iter()
            .try_fold(0usize, |w, &m| self.dim.checked_mul(m).map(|c| w.max(c)));
        let sizes = [self.state_dim, self.local_dim, self.global_dim, self.kernel];
        if widest.is_none_or(|w| w > Self::MAX_WIDTH)
            || sizes.iter().any(|&n| n > Self::MAX_WIDTH)
            || self.dim_mults.len() > 8
        {
            return fail(format!(
                "channels (dim × dim_mults), state_dim, local_dim, global_dim and kernel must \
                 be at most {}, with at most 8 levels",
                Self::MAX_WIDTH
            ));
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

/// Creates the parameters (in the seeded stream's order, under their checkpoint names) and the
/// layers that address them in the flat parameter vector.
struct Builder {
    params: Params,
    tensors: Vec<Tensor>,
    offset: usize,
    groups: usize,
}

impl Builder {
    fn slot(&mut self, tensor: Tensor) -> Slot {
        let slot = Slot {
            index: self.tensors.len(),
            offset: self.offset,
            len: tensor.elem_count(),
        };
        self.offset += slot.len;
        self.tensors.push(tensor);
        slot
    }

    fn dense(&mut self, name: &str, inputs: usize, outputs: usize) -> Result<Dense> {
        let (weight, bias) = self.params.linear(name, inputs, outputs)?;
        Ok(Dense {
            shape: Linear { inputs, outputs },
            weight: self.slot(weight),
            bias: self.slot(bias),
        })
    }

    /// A "same" convolution (odd kernel, padding k/2), initialised like PyTorch's.
    fn conv(
        &mut self,
        name: &str,
        inputs: usize,
        outputs: usize,
        kernel: usize,
    ) -> Result<Convolution> {
        let bound = 1.0 / ((inputs * kernel) as f64).sqrt();
        let weight =
            self.params
                .uniform(&format!("{name}.weight"), &[outputs, inputs, kernel], bound)?;
        let bias = self
            .params
            .uniform(&format!("{name}.bias"), &[outputs], bound)?;
        Ok(Convolution {
            shape: Conv1d::same(inputs, outputs, kernel),
            weight: self.slot(weight),
            bias: self.slot(bias),
        })
    }

    /// Conv1d + GroupNorm (affine, γ = 1 and β = 0 at first) + Mish.
    fn conv_block(
        &mut self,
        name: &str,
        inputs: usize,
        outputs: usize,
        kernel: usize,
    ) -> Result<ConvBlock> {
        let conv = self.conv(&format!("{name}.conv"), inputs, outputs, kernel)?;
        let weight = self
            .params
            .constant(&format!("{name}.norm.weight"), &[outputs], 1.0)?;
        let bias = self
            .params
            .constant(&format!("{name}.norm.bias"), &[outputs], 0.0)?;
        let norm = Norm {
            shape: GroupNorm {
                channels: outputs,
                groups: self.groups,
                epsilon: 1e-5,
            },
            weight: self.slot(weight),
            bias: self.slot(bias),
        };
        Ok(ConvBlock { conv, norm })
    }

    fn residual(
        &mut self,
        name: &str,
        inputs: usize,
        outputs: usize,
        cond: usize,
        kernel: usize,
    ) -> Result<Residual> {
        Ok(Residual {
            first: self.conv_block(&format!("{name}.first"), inputs, outputs, kernel)?,
            second: self.conv_block(&format!("{name}.second"), outputs, outputs, kernel)?,
            film: self.dense(&format!("{name}.film"), cond, 2 * outputs)?,
            skip: (inputs != outputs)
                .then(|| self.conv(&format!("{name}.skip"), inputs, outputs, 1))
                .transpose()?,
        })
    }

    fn pair(
        &mut self,
        name: &str,
        inputs: usize,
        outputs: usize,
        cond: usize,
        kernel: usize,
    ) -> Result<[Residual; 2]> {
        Ok([
            self.residual(&format!("{name}.0"), inputs, outputs, cond, kernel)?,
            self.residual(&format!("{name}.1"), outputs, outputs, cond, kernel)?,
        ])
    }
}

/// The temporal U-Net.
pub struct TemporalUnet {
    config: UnetConfig,
    params: Params,
    program: Arc<Program>,
    /// The parameters in the flat vector's order.
    tensors: Vec<Tensor>,
    gradients: op::Gradients,
}

impl TemporalUnet {
    /// A network with its parameters drawn from `params`' seeded stream.
    pub fn new(config: &UnetConfig, params: Params) -> Result<Self> {
        config.validate()?;
        let (dim, k) = (config.dim, config.kernel);
        let cond = dim + config.global_dim;
        let mut b = Builder {
            params,
            tensors: Vec::new(),
            offset: 0,
            groups: config.groups,
        };
        let time = [
            b.dense("time.0", dim, 4 * dim)?,
            b.dense("time.1", 4 * dim, dim)?,
        ];
        let widths: Vec<usize> = config.dim_mults.iter().map(|m| dim * m).collect();
        let inputs = config.state_dim + config.local_dim;
        let mut down = Vec::new();
        let mut channels = inputs;
        for (i, &w) in widths.iter().enumerate() {
            down.push(b.pair(&format!("down{i}"), channels, w, cond, k)?);
            channels = w;
        }
        let middle = b.pair("middle", channels, channels, cond, k)?;
        let mut up = Vec::new();
        for (i, &w) in widths.iter().enumerate().rev() {
            up.push(b.pair(&format!("up{i}"), channels + w, w, cond, k)?);
            channels = w;
        }
        let head = (
            b.conv_block("head.block", dim, dim, k)?,
            b.conv("head.out", dim, config.state_dim, 1)?,
        );
        let program = Program {
            state_dim: config.state_dim,
            inputs,
            global_dim: config.global_dim,
            dim,
            time,
            down,
            middle,
            up,
            head,
            sizes: b.tensors.iter().map(Tensor::elem_count).collect(),
        };
        Ok(Self {
            config: config.clone(),
            params: b.params,
            program: Arc::new(program),
            tensors: b.tensors,
            gradients: Default::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &UnetConfig {
        &self.config
    }

    /// The floating-point operations of one training step on a batch of `batch` chains of
    /// `length` states: forward, backward and AdamW (see [`StepFlops`]).
    pub fn step_flops(&self, batch: usize, length: usize) -> StepFlops {
        let forward = self.program.forward_flops(batch, length);
        StepFlops {
            forward,
            backward: 2.0 * forward,
            optimiser: ADAMW_FLOPS * self.program.sizes.iter().sum::<usize>() as f64,
        }
    }

    /// The trainable parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// ε̂ `[B, D, M]` for the noisy chains `x` `[B, D, M]` at diffusion steps `k` `[B]`
    /// (f32), with `global` `[B, G]` and `local` `[B, C_l, M]` (None when C_l = 0),
    /// differentiable with respect to the parameters and the three inputs.
    pub fn forward(
        &self,
        x: &Tensor,
        k: &Tensor,
        global: &Tensor,
        local: Option<&Tensor>,
    ) -> Result<Tensor> {
        let (chains, steps) = self.inputs(x, k, global, local)?;
        let flat: Vec<Tensor> = self
            .tensors
            .iter()
            .map(Tensor::flatten_all)
            .collect::<candle_core::Result<_>>()?;
        let params = Tensor::cat(&flat, 0)?;
        let op = UnetOp::new(self.program.clone(), steps, self.gradients.clone());
        Ok(chains
            .contiguous()?
            .apply_op3(&global.contiguous()?, &params, op)?)
    }

    /// The same ε̂ as [`TemporalUnet::forward`] with no gradient: the parameters are read in
    /// place and nothing is kept for a backward pass (the samplers' path).
    pub fn infer(
        &self,
        x: &Tensor,
        k: &Tensor,
        global: &Tensor,
        local: Option<&Tensor>,
    ) -> Result<Tensor> {
        let (chains, steps) = self.inputs(x, k, global, local)?;
        let (batch, _, length) = chains.dims3()?;
        let chains = chains.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        let global = global.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        let guards: Vec<_> = self
            .tensors
            .iter()
            .map(Tensor::storage_and_layout)
            .collect();
        let weights = guards
            .iter()
            .map(|(storage, layout)| match &**storage {
                candle_core::Storage::Cpu(storage) => Ok(subdiff_nn::cpu::contiguous_f32(
                    storage,
                    layout,
                    "parameters",
                )?),
                _ => Err(DiffusionError::Shape("the U-Net runs on the CPU".into())),
            })
            .collect::<Result<Vec<_>>>()?;
        let (out, _) =
            op::forward_chunks(&self.program, &weights, &chains, &global, &steps, length);
        drop(weights);
        drop(guards);
        Ok(Tensor::from_vec(
            out,
            (batch, self.config.state_dim, length),
            x.device(),
        )?)
    }

    /// Checks the shapes; the chains with their local conditioning `[B, D + C_l, M]` and the
    /// steps.
    fn inputs(
        &self,
        x: &Tensor,
        k: &Tensor,
        global: &Tensor,
        local: Option<&Tensor>,
    ) -> Result<(Tensor, Vec<f32>)> {
        let (batch, channels, length) = x.dims3()?;
        if channels != self.config.state_dim || length < 2 {
            return Err(DiffusionError::Shape(format!(
                "chains must be [B, {}, M >= 2], got {:?}",
                self.config.state_dim,
                x.dims()
            )));
        }
        let chains = match (local, self.config.local_dim) {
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
        if global.dims() != [batch, self.config.global_dim] {
            return Err(DiffusionError::Shape(format!(
                "global conditioning must be [{batch}, {}], got {:?}",
                self.config.global_dim,
                global.dims()
            )));
        }
        if k.dims() != [batch] {
            return Err(DiffusionError::Shape(format!(
                "diffusion steps must be [{batch}], got {:?}",
                k.dims()
            )));
        }
        Ok((chains, k.to_dtype(candle_core::DType::F32)?.to_vec1()?))
    }
}
