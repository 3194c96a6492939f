//! Network plumbing shared by the subgoal diffuser and the reachability model, on candle's
//! CPU backend, written for determinism and exact resumption:
//!
//! - [`Params`]: named parameters initialised from a seeded stream (candle's CPU generator
//!   cannot be seeded), in name order;
//! - [`AdamW`]: with explicit weight decay and saveable moments; [`Ema`], an average of the
//!   weights paired with them by name; [`Training`], both with their part of a checkpoint;
//! - [`Normalizer`]: per-feature statistics stored with the model;
//! - [`Trainer`]: a model trained step by step, checkpointed, resumed exactly;
//! - [`checkpoint`]: safetensors + TOML with a format version, written atomically;
//! - [`Mlp`]: Linear + Mish layers under stable parameter names;
//! - [`mish`] and [`group_norm`]: fused ops (one pass forward, one back), Mish's gradient
//!   finite for large inputs;
//! - [`cpu`]: channels-last layer kernels on slices with hand-written backward passes (GEMM,
//!   convolution, linear, GroupNorm, Mish), for networks run as one op outside the graph;
//! - [`conv1d`]: a 1-D convolution with correct kernel gradients for batches (candle 0.11's
//!   CPU `conv1d` gets them wrong when the batch has more than one chain);
//! - [`KernelLevel`]: the SIMD level the matrix products run on, which decides the last bits:
//!   `x86-64-v3` on every x86-64 CPU by default, `x86-64-v4` (gemm's AVX-512 kernels) with the
//!   feature `avx512`;
//! - [`linear`]: a linear layer as one op, its bias gradient summed without candle's strided
//!   reduction;
//! - [`group_max`]: the maximum over each group's members, for set encoders;
//! - [`conv3d`]: a 3-D convolution with any stride and zero padding, with its backward pass
//!   (candle 0.11 has none), for encoders of voxel grids.
//!
//! ```
//! use candle_core::{Device, Tensor};
//! use subdiff_nn::{AdamW, AdamWConfig, Params};
//!
//! // Fit y = 2x with one weight.
//! let device = Device::Cpu;
//! let mut params = Params::new(0, &device);
//! let w = params.uniform("w", &[1], 0.1)?;
//! let mut adam = AdamW::new(AdamWConfig { learning_rate: 0.05, ..Default::default() }, &params)?;
//! let x = Tensor::new(&[1.0f32, 2.0, 3.0], &device)?;
//! for _ in 0..300 {
//!     let loss = (x.broadcast_mul(params.get("w").unwrap().as_tensor())? - (&x * 2.0)?)?.sqr()?.mean_all()?;
//!     adam.step(&params, &loss.backward()?)?;
//! }
//! let fitted = params.get("w").unwrap().as_tensor().to_vec1::<f32>()?[0];
//! assert!((fitted - 2.0).abs() < 1e-2, "{fitted}");
//! # let _ = w;
//! # Ok::<(), subdiff_nn::NnError>(())
//! ```
#![warn(missing_docs)]

mod activation;
mod adamw;
pub mod checkpoint;
mod conv;
mod conv3d;
pub mod cpu;
mod ema;
mod error;
mod kernel;
mod linear;
mod mlp;
mod norm;
mod normalizer;
mod params;
mod pool;
mod simd;
mod trainer;
mod training;

pub use activation::mish;
pub use adamw::{AdamW, AdamWConfig};
pub use conv::conv1d;
pub use conv3d::conv3d;
pub use ema::Ema;
pub use error::{NnError, Result, SavedProblem};
pub use linear::linear;
pub use mlp::Mlp;
pub use norm::group_norm;
pub use normalizer::Normalizer;
pub use params::Params;
pub use pool::group_max;
pub use simd::KernelLevel;
pub use trainer::{Trainer, step_stream};
pub use training::Training;
