//! Reachability between object states (the paper's Adaptive Subgoal Resolution section): a
//! classifier p_ψ(k | o_a, o_b) of the travel time in 40 bins, learnt from the random policy's
//! trajectories, and its soft minimum d̂(o_a, o_b) = −α log Σₖ p_ψ(k) e^{−k/α}, the estimated
//! least number of control steps from o_a to o_b. A subgoal is reachable from its predecessor
//! when d̂ < H, the MPC horizon; the diffuser also redistributes subgoals along d̂.
//!
//! - [`ReachabilityModel`]: the classifier, batched [`ReachabilityModel::distance`] and
//!   [`ReachabilityModel::reachable`];
//! - [`ReachabilityTrainer`]: cross-entropy training with checkpoints and exact resumption;
//! - [`evaluate`]: MAE against a constant predictor, precision and recall at H.
#![warn(missing_docs)]

mod config;
mod error;
mod eval;
mod model;
mod pairs;
mod train;

pub use config::ReachabilityConfig;
pub use error::{ReachabilityError, Result};
pub use eval::{Evaluation, evaluate};
pub use model::{KIND, ReachabilityModel, soft_min};
pub use pairs::{PairBatch, evaluation_pairs, far_pairs, split, training_pairs};
pub use train::{ReachabilityTrainer, export};
