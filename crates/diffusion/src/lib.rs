//! The coarse-to-fine subgoal diffuser (the paper's Method section): a DDPM over chains of
//! object states, p_θ(τ^l | o_cur, o_G, τ^{l−1}), with a temporal U-Net. No simulator here:
//! it trains on any dataset in the `subdiff-dataset` format.
//!
//! - [`NoiseSchedule`] (cosine), [`denoising_loss`] (ε-prediction, the inpainted ends masked)
//!   and [`sample`] (ancestral DDPM, or DDIM in few steps), the ends held at every step;
//! - [`TemporalUnet`]: Conv1d–GroupNorm–Mish residual blocks with FiLM from the time step and
//!   the global conditioning, per-position conditioning channels, any chain length M ≥ 2
//!   (resampling by [`interpolation_matrix`], which also takes moved positions: the hook for
//!   reachability-based redistribution);
//! - [`SubgoalDiffuser`]: the U-Net with the level encoder f_φ, the normaliser and the
//!   schedule; [`SubgoalDiffuser::sample_level`] refines one level from a [`LevelQuery`];
//! - [`DiffusionTrainer`]: the hierarchy's training samples ([`level_batch`]), AdamW, an EMA
//!   of the weights, versioned checkpoints and exact resumption;
//! - the scene conditioning ([`SceneConfig`], Method 4.1), trained end to end with the
//!   diffuser: the global encoder [`SceneCnn`] over a [`SceneVolume`] (the truncated SDF on a
//!   voxel grid over the workspace), and the local [`PointNet`] over the object's point cloud
//!   at o_cur, built from its keypoints ([`CloudSpec`]) with each point's distance to the
//!   scene, grouped by [`farthest_point_sampling`] and [`ball_query`]; at sampling, a
//!   [`SceneContext`] holds an episode's scene and its global feature.
//!
//! ```
//! use candle_core::Device;
//! use subdiff_dataset::{Dataset, DatasetMeta, Trajectory};
//! use subdiff_diffusion::{DiffusionTrainer, LevelQuery, Sampler, TrainConfig};
//! use subdiff_nn::Trainer;
//!
//! // Eight straight-line trajectories of one keypoint (D = 3), 16 steps each.
//! let meta = DatasetMeta {
//!     task: "line".into(), timestep: 0.02, substeps: 1, seed: 0,
//!     keypoint_names: vec!["k0".into()],
//!     model: None,
//!     policy: None,
//! };
//! let mut dataset = Dataset::new(meta, 16, 0)?;
//! for id in 0..8u64 {
//!     let keypoints = (0..=16).flat_map(|t| [t as f64 / 16.0, 0.1 * id as f64, 0.0]).collect();
//!     let (gripper, actions) = (vec![0.0; 17 * 3], vec![0.0; 16 * 3]);
//!     dataset.push(&Trajectory { id, keypoints, gripper, actions, obstacles: vec![] })?;
//! }
//!
//! // A small model (the defaults are the paper's); o_cur and o_G: 2 × 3 global features.
//! let mut config = TrainConfig::default();
//! config.model.unet.state_dim = 3;
//! config.model.unet.global_dim = 6;
//! config.model.unet.dim = 8;
//! config.model.unet.dim_mults = vec![1, 2];
//! config.model.unet.groups = 4;
//! config.batch_size = 4;
//! let mut trainer = DiffusionTrainer::new(&config, &dataset, (0..8).collect(), &Device::Cpu)?;
//! for _ in 0..3 {
//!     assert!(trainer.step()?.is_finite());
//! }
//!
//! // Level 2 (5 states) refining level 1 (3 states), sampled from the EMA weights.
//! let model = trainer.ema_model()?;
//! let (start, goal) = ([0.0f32, 0.3, 0.0], [1.0f32, 0.3, 0.0]);
//! let coarse = vec![start.to_vec(), vec![0.5, 0.3, 0.0], goal.to_vec()];
//! let query = LevelQuery {
//!     o_cur: &start, o_goal: &goal, previous: &coarse,
//!     positions: &[0.0, 0.5, 1.0], length: 5, scene: None, history: &[],
//! };
//! let chains = model.sample_level(&query, 2, Sampler::Ddim(10), 7)?;
//! assert_eq!((chains.len(), chains[0].len(), chains[0][0].len()), (2, 5, 3));
//! assert_eq!((&chains[0][0], &chains[0][4]), (&start.to_vec(), &goal.to_vec()));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod data;
mod error;
mod interpolation;
mod model;
mod process;
mod scene;
mod schedule;
mod train;
mod unet;

pub use data::{LevelBatch, even_indices, level_batch};
pub use error::{DiffusionError, Result};
pub use interpolation::{even_positions, interpolation_matrix};
pub use model::{DiffuserConfig, LevelQuery, Normalization, SubgoalDiffuser};
pub use process::{
    Conditioned, Denoiser, Held, LossWeighting, Prediction, Sampler, denoising_loss, gaussian,
    inpaint, prefix_mask, q_sample, sample,
};
pub use scene::{
    CloudSpec, GlobalScene, LocalScene, PointNet, PointNetConfig, SceneCnn, SceneCnnConfig,
    SceneConfig, SceneContext, SceneVolume, SetAbstraction, VolumeSpec, ball_query,
    farthest_point_sampling, point_distances,
};
pub use schedule::{NoiseSchedule, ScheduleConfig};
pub use train::{DiffusionTrainer, KIND, LrSchedule, TrainConfig, check_batch_and_ema, export};
pub use unet::{ADAMW_FLOPS, StepFlops, TemporalUnet, UnetConfig};
