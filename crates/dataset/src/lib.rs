//! The offline dataset of the Subgoal Diffuser (the paper's Implementation section): N
//! trajectories of T control steps collected by a random policy, in one safetensors file.
//! No simulator and no network: the collector writes through it, the trainers read through it.
//!
//! | tensor | dtype | shape | meaning |
//! |---|---|---|---|
//! | `keypoints` | f32 | `[N, T+1, K, 3]` | object keypoints of states 0…T, metres |
//! | `gripper` | f32 | `[N, T+1, 3]` | gripper positions of states 0…T, metres |
//! | `actions` | f32 | `[N, T, 3]` | gripper displacements, metres; action t takes state t to t+1 |
//! | `obstacles` | f32 | `[N, B, 11]` | per solid of the scene (planes included): kind, position (3), quaternion (4), sizes (3); zero rows beyond `obstacle_count` (see [`obstacle`]) |
//! | `obstacle_count` | i64 | `[N]` | solids in each trajectory's scene |
//! | `trajectory_id` | i64 | `[N]` | index in the whole collection run, ascending |
//!
//! The header metadata holds `format` (`subdiff-dataset`), `format_version` (2), `task`,
//! `timestep`, `substeps`, `seed`, `keypoint_names` (comma-separated, K of them) and, when
//! recorded, `model` (the simulation model's fingerprint) and `policy` (the collecting policy's
//! settings where they are not the paper's random policy, e.g. `turn_fraction = 0.3, …`). Python
//! reads it with `safetensors.numpy.load_file` and `safe_open(...).metadata()`.
//!
//! ```
//! use subdiff_dataset::{Dataset, DatasetMeta, Trajectory};
//!
//! let meta = DatasetMeta {
//!     task: "rope".into(),
//!     timestep: 0.002,
//!     substeps: 10,
//!     seed: 7,
//!     keypoint_names: vec!["k0".into(), "k1".into()],
//!     model: None,
//!     policy: None,
//! };
//! let mut dataset = Dataset::new(meta, 2, 0)?; // T = 2 steps, no obstacles
//! dataset.push(&Trajectory {
//!     id: 0,
//!     keypoints: vec![0.0; 3 * 2 * 3],
//!     gripper: vec![0.0, 0.0, 0.1, 0.01, 0.0, 0.1, 0.02, 0.0, 0.1],
//!     actions: vec![0.01, 0.0, 0.0, 0.01, 0.0, 0.0],
//!     obstacles: vec![],
//! })?;
//! let path = std::env::temp_dir().join("subdiff-dataset-doctest.safetensors");
//! dataset.write(&path)?;
//! assert_eq!(Dataset::read(&path)?, dataset);
//! # std::fs::remove_file(&path).ok();
//! # Ok::<(), subdiff_dataset::DatasetError>(())
//! ```
#![warn(missing_docs)]

mod dataset;
mod error;
mod file;
mod merge;
mod meta;
pub mod obstacle;
mod validate;

pub use dataset::{Dataset, Trajectory};
pub use error::{DatasetError, Result};
pub use meta::{DatasetMeta, FORMAT, FORMAT_VERSION};
