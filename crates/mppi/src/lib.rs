//! Model predictive path integral control (MPPI) over any batched dynamics, and the Subgoal
//! Diffuser's goal-set cost. No simulator: the caller brings the world as a [`BatchCost`]
//! (a rollout pool, a learned model, a closure) or as per-step parts through [`Stepwise`].
//!
//! - [`Mppi`] with [`MppiConfig`] (the paper's K = 80, H = 10, Σ = 0.001·I, λ = 0.02,
//!   5 then 2 iterations): a command returns the next controls and warm-starts the plan;
//! - [`GoalSetCost`] with [`GoalSetConfig`]: the paper's cost over a [`SubgoalChain`] and any
//!   signed distance ([`subdiff_sdf::SignedDistance`]: a closure or an sdf scene).
//!
//! Steering a 1-D point to 1.0 (state: position; control: velocity step):
//!
//! ```
//! use subdiff_mppi::{Mppi, MppiConfig, Stepwise};
//!
//! let config = MppiConfig {
//!     noise_sigma: vec![1e-4],
//!     u_min: vec![-0.2],
//!     u_max: vec![0.2],
//!     u_init: vec![0.0],
//!     temperature: 1e-3,
//!     ..MppiConfig::default()
//! };
//! let mut mppi = Mppi::new(config)?;
//! let mut problem = Stepwise {
//!     dynamics: |x: &f64, u: &[f64]| x + u[0],
//!     running_cost: |x: &f64, _u: &[f64]| (x - 1.0).powi(2),
//!     terminal_cost: |_x: &f64| 0.0,
//! };
//! let mut x = 0.0;
//! for _ in 0..30 {
//!     let command = mppi.command(&x, &mut problem)?;
//!     x += command.actions[0];
//! }
//! assert!((x - 1.0).abs() < 0.02, "ended at {x}");
//! # Ok::<(), subdiff_mppi::MppiError>(())
//! ```
#![warn(missing_docs)]

mod chain;
mod config;
mod error;
mod goal_set;
mod noise;
mod optimizer;
mod problem;

pub use chain::{DEFAULT_REACH_THRESHOLD, SubgoalChain, stacked_distance};
pub use config::MppiConfig;
pub use error::{EvalError, MppiError, Result};
pub use goal_set::{GoalSetConfig, GoalSetCost};
pub use optimizer::{Command, Diagnostics, Mppi};
pub use problem::{BatchCost, ControlBatch, Stepwise};
