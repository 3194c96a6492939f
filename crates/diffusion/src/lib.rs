//! The coarse-to-fine subgoal diffuser (the paper's Method section): a DDPM over chains of
//! object states, p_θ(τ^l | o_cur, o_G, τ^{l−1}), with a temporal U-Net.
//!
//! So far: the cosine [`NoiseSchedule`], [`interpolation_matrix`] between chains of any two
//! lengths (and positions), the [`TemporalUnet`] with FiLM global conditioning and
//! per-position conditioning channels for every chain length M ≥ 2, and the process:
//! [`denoising_loss`] (ε-prediction, ends inpainted and masked) and [`sample`] (DDPM, DDIM)
//! with the ends held fixed. The level encoder f_φ, the hierarchy's training data, EMA and
//! checkpoints are the open part of the diffusion issue.
//!
//! ```
//! use candle_core::{Device, Tensor};
//! use subdiff_diffusion::{TemporalUnet, UnetConfig};
//! use subdiff_nn::Params;
//!
//! let device = Device::Cpu;
//! let config = UnetConfig { local_dim: 0, ..UnetConfig::default() };
//! let unet = TemporalUnet::new(&config, Params::new(0, &device))?;
//! let chains = Tensor::zeros((4, 30, 7), candle_core::DType::F32, &device)?; // B = 4, M = 7
//! let steps = Tensor::new(&[1f32, 20.0, 50.0, 99.0], &device)?;
//! let global = Tensor::zeros((4, 60), candle_core::DType::F32, &device)?;
//! let eps = unet.forward(&chains, &steps, &global, None)?;
//! assert_eq!(eps.dims(), [4, 30, 7]);
//! # Ok::<(), subdiff_diffusion::DiffusionError>(())
//! ```
#![warn(missing_docs)]

mod data;
mod error;
mod interpolation;
mod model;
mod process;
mod schedule;
mod train;
mod unet;

pub use data::{LevelBatch, even_indices, level_batch};
pub use error::{DiffusionError, Result};
pub use interpolation::{even_positions, interpolation_matrix};
pub use model::{DiffuserConfig, LevelQuery, SubgoalDiffuser};
pub use process::{
    Conditioned, Denoiser, Sampler, denoising_loss, gaussian, inpaint, q_sample, sample,
};
pub use schedule::{NoiseSchedule, ScheduleConfig};
pub use train::{DiffusionTrainer, KIND, TrainConfig};
pub use unet::{TemporalUnet, UnetConfig, resample, sinusoidal_embedding};
