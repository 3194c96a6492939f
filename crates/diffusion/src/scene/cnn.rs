//! The global scene encoder (Method 4.1): a small 3-D convolutional network over a
//! [`SceneVolume`](super::SceneVolume). Stride-2 convolutions (kernel 3, padding 1), each
//! followed by GroupNorm and Mish, halve the grid at every level; the mean over the remaining
//! voxels and a linear map give the feature that joins the diffuser's global conditioning.

use candle_core::Tensor;
use serde::{Deserialize, Serialize};
use subdiff_nn::{Params, conv3d, group_norm, mish};

use crate::error::{DiffusionError, Result};

/// The encoder's sizes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneCnnConfig {
    /// Output channels of each stride-2 level (default 8, 16, 32, 32: a 32³ grid ends at 2³).
    pub channels: Vec<usize>,
    /// GroupNorm's groups (each level's channels a multiple).
    pub groups: usize,
    /// The feature's size.
    pub feature: usize,
}

impl Default for SceneCnnConfig {
    fn default() -> Self {
        Self {
            channels: vec![8, 16, 32, 32],
            groups: 4,
            feature: 32,
        }
    }
}

impl SceneCnnConfig {
    /// Checks the sizes.
    pub fn validate(&self) -> Result<()> {
        let widest = self.channels.iter().copied().max().unwrap_or(0);
        if self.channels.is_empty()
            || self.feature == 0
            || self.groups == 0
            || self
                .channels
                .iter()
                .any(|&c| c == 0 || !c.is_multiple_of(self.groups))
            || widest.max(self.feature) > crate::UnetConfig::MAX_WIDTH
        {
            return Err(DiffusionError::Config(format!(
                "scene CNN: channels {:?} must be non-empty positive multiples of {} groups, \
                 and they and the feature ({}) at most {}",
                self.channels,
                self.groups,
                self.feature,
                crate::UnetConfig::MAX_WIDTH
            )));
        }
        Ok(())
    }
}

/// One level: its convolution and its GroupNorm's affine parameters.
struct Level {
    weight: Tensor,
    bias: Tensor,
    scale: Tensor,
    shift: Tensor,
}

/// The global scene encoder.
pub struct SceneCnn {
    config: SceneCnnConfig,
    levels: Vec<Level>,
    head: (Tensor, Tensor),
}

impl SceneCnn {
    /// A fresh encoder, its parameters drawn from `params` under `prefix` (PyTorch's
    /// initialisation: uniform in ±1/√fan-in; GroupNorm at identity).
    pub fn new(config: &SceneCnnConfig, params: &mut Params, prefix: &str) -> Result<Self> {
        config.validate()?;
        let mut levels = Vec::new();
        let mut inputs = 1;
        for (i, &outputs) in config.channels.iter().enumerate() {
            let name = |part: &str| format!("{prefix}.level{i}.{part}");
            let bound = 1.0 / ((inputs * 27) as f64).sqrt();
            levels.push(Level {
                weight: params.uniform(&name("weight"), &[outputs, inputs, 3, 3, 3], bound)?,
                bias: params.uniform(&name("bias"), &[outputs], bound)?,
                scale: params.constant(&name("norm.weight"), &[outputs], 1.0)?,
                shift: params.constant(&name("norm.bias"), &[outputs], 0.0)?,
            });
            inputs = outputs;
        }
        let head = params.linear(&format!("{prefix}.head"), inputs, config.feature)?;
        Ok(Self {
            config: config.clone(),
            levels,
            head,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SceneCnnConfig {
        &self.config
    }

    /// The features `[B, feature]` of the volumes `[B, 1, D, H, W]` (values of
    /// [`SceneVolume`](super::SceneVolume)).
    pub fn forward(&self, volumes: &Tensor) -> Result<Tensor> {
        let mut x = volumes.clone();
        for level in &self.levels {
            let y = conv3d(&x, &level.weight, Some(&level.bias), 2, 1)?;
            let (batch, channels, d, h, w) = y.dims5()?;
            let flat = y.reshape((batch, channels, d * h * w))?;
            let normed = group_norm(&flat, &level.scale, &level.shift, self.config.groups, 1e-5)?;
            x = mish(&normed)?.reshape((batch, channels, d, h, w))?;
        }
        let pooled = x.flatten_from(2)?.mean(2)?;
        let (weight, bias) = &self.head;
        Ok(pooled.matmul(&weight.t()?)?.broadcast_add(bias)?)
    }
}
