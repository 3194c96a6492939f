//! The paper's learned baselines (its Baselines section), trained on the same random-policy
//! dataset as the Subgoal Diffuser and with the same diffusion process and network
//! (`subdiff-diffusion`): no simulator here.
//!
//! - [`DiffusionPolicy`] (Chi et al., 2023), goal-conditioned with hindsight relabelling: a
//!   DDPM over chunks of the next 16 gripper actions, FiLM-conditioned on the last two
//!   observations and the goal; [`PolicyTrainer`] trains it ([`hindsight_batch`]);
//!   [`DiffusionPolicy::act`] samples a chunk by DDIM.
//! - [`DecisionDiffuser`] (Ajay et al., 2023): a diffusion over a dense trajectory of 100
//!   object states, the current one and the goal held at its ends, and an inverse-dynamics MLP
//!   (o_t, o_{t+1}, gripper) → u_t; [`DecisionTrainer`] trains both at once
//!   ([`window_batch`]); [`DecisionDiffuser::plan`] and [`DecisionDiffuser::act`].
//!
//! Both are [`Learned`]: one [`BaselineTrainer`] trains either (AdamW, an EMA of the weights,
//! checkpoints that resume exactly), [`export`] writes its inference export and [`load`] reads
//! it back. They share [`UnetWidths`] and [`Normalizers`].
//!
//! ```
//! use candle_core::Device;
//! use subdiff_baselines::{PolicyTrainConfig, PolicyTrainer};
//! use subdiff_dataset::{Dataset, DatasetMeta, Trajectory};
//! use subdiff_nn::Trainer;
//!
//! // Four trajectories of one keypoint (D = 3) pushed along x, 20 steps each.
//! let meta = DatasetMeta {
//!     task: "push".into(), timestep: 0.02, substeps: 1, seed: 0,
//!     keypoint_names: vec!["k0".into()],
//!     model: None,
//!     policy: None,
//! };
//! let mut dataset = Dataset::new(meta, 20, 0)?;
//! for id in 0..4u64 {
//!     let keypoints = (0..=20).flat_map(|t| [0.01 * t as f64, 0.1 * id as f64, 0.0]).collect();
//!     let gripper = (0..=20).flat_map(|t| [0.01 * t as f64 - 0.05, 0.1 * id as f64, 0.0]).collect();
//!     let actions = (0..20).flat_map(|_| [0.01, 0.0, 0.0]).collect();
//!     dataset.push(&Trajectory { id, keypoints, gripper, actions, obstacles: vec![] })?;
//! }
//!
//! // A small network (the defaults are Chi et al.'s shape at our sizes).
//! let mut config = PolicyTrainConfig::default();
//! config.model.unet.dim = 8;
//! config.model.unet.dim_mults = vec![1, 2];
//! config.model.unet.groups = 4;
//! config.batch_size = 4;
//! let mut trainer = PolicyTrainer::new(&config, &dataset, (0..4).collect(), &Device::Cpu)?;
//! for _ in 0..3 {
//!     assert!(trainer.step()?.is_finite());
//! }
//!
//! // A chunk of 16 actions from the last two observations (keypoint, then gripper).
//! let policy = trainer.ema_model()?;
//! let history = vec![vec![0.0, 0.0, 0.0, -0.05, 0.0, 0.0], vec![0.01, 0.0, 0.0, -0.04, 0.0, 0.0]];
//! let chunk = policy.act(&history, &[0.15, 0.0, 0.0], 7)?;
//! assert_eq!(chunk.len(), 16);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod decision_diffuser;
mod diffusion_policy;
mod error;
mod shared;
mod trainer;

pub use decision_diffuser::{
    DecisionConfig, DecisionDiffuser, DecisionTrainConfig, DecisionTrainer, InverseConfig,
    KIND as DECISION_KIND, WindowBatch, window_batch,
};
pub use diffusion_policy::{
    DiffusionPolicy, HindsightBatch, KIND as POLICY_KIND, PolicyConfig, PolicyTrainConfig,
    PolicyTrainer, hindsight_batch,
};
pub use error::{BaselineError, Result};
pub use shared::{Normalizers, UnetWidths};
pub use trainer::{BaselineTrainConfig, BaselineTrainer, Learned, ModelConfig, export, load};
