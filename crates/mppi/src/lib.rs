//! Model predictive path integral control (MPPI) over any batched dynamics, and the Subgoal
//! Diffuser's goal-set cost. No simulator: the caller brings the world as a [`BatchCost`]
//! (a rollout pool, a learned model, a closure) or as per-step parts through [`Stepwise`].
//!
//! - [`Mppi`] with [`MppiConfig`] (the paper's K = 80, H = 10, Σ = 0.001·I, λ = 0.02,
//!   5 then 2 iterations): a command returns the next controls and warm-starts the plan;
//! - [`GoalSetCost`] with [`GoalSetConfig`]: the paper's cost over a [`SubgoalChain`] and any
//!   signed distance ([`subdiff_sdf::SignedDistance`]: a closure or an sdf scene).
//!
//! Steering a 2-D point mass around an obstacle (`examples/point_mass.rs`):
//!
#![doc = concat!("```\n", include_str!("../examples/point_mass.rs"), "```")]
#![warn(missing_docs)]

mod chain;
mod config;
mod error;
mod goal_set;
mod noise;
mod optimizer;
mod problem;

pub use chain::{DEFAULT_REACH_THRESHOLD, ReachRule, SubgoalChain, stacked_distance};
pub use config::MppiConfig;
pub use error::{EvalError, MppiError, Result};
pub use goal_set::{GoalSetConfig, GoalSetCost};
pub use optimizer::{Command, Diagnostics, Mppi};
pub use problem::{BatchCost, ControlBatch, Stepwise};
