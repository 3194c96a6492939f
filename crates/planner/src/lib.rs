//! The Subgoal Diffuser system: subgoal generation, the MPC loop, the MPPI-alone planner and
//! the baselines, each a [`subdiff_tasks::Planner`]. So far: [`MppiPlanner`] (MPPI alone) and
//! [`GoalSetRollouts`], MPPI's batched cost over MuJoCo rollouts and the paper's goal-set cost.
//!
//! ```
//! use subdiff_dynamics::{ControlConfig, Model, RolloutPool, Rollouts, Simulator};
//! use subdiff_mppi::{GoalSetConfig, Mppi, MppiConfig};
//! use subdiff_planner::GoalSetRollouts;
//!
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/models/chain.xml");
//! let model = Model::from_xml_path(path, ControlConfig::default())?;
//! let mut sim = Simulator::new(&model)?;
//! let pool = RolloutPool::new(&model, 2)?;
//! // The goal: the chain as it is now, lifted by 5 cm.
//! let goal: Vec<f64> = sim.observe().keypoints.iter().flat_map(|k| [k[0], k[1], k[2] + 0.05]).collect();
//! let subgoals = vec![goal.clone()];
//! let no_obstacles = |_: [f64; 3]| f64::INFINITY;
//! let config = MppiConfig { num_samples: 16, horizon: 5, ..MppiConfig::default() };
//! let mut mppi = Mppi::new(config)?;
//! let before = subdiff_mppi::stacked_distance(&sim.observe().stacked_keypoints(), &goal);
//! let mut buffer = Rollouts::new(16, 5, model.num_keypoints());
//! let mut previous = [0.0; 3];
//! for _ in 0..5 {
//!     let mut cost = GoalSetRollouts::new(&pool, &mut buffer, &GoalSetConfig::default(), &subgoals, &no_obstacles, previous);
//!     let command = mppi.command(&sim.state(), &mut cost)?;
//!     previous = sim.step([command.actions[0], command.actions[1], command.actions[2]])?;
//! }
//! let after = subdiff_mppi::stacked_distance(&sim.observe().stacked_keypoints(), &goal);
//! assert!(after < before, "{after} >= {before}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod mppi_planner;
mod rollout_cost;

pub use mppi_planner::MppiPlanner;
pub use rollout_cost::GoalSetRollouts;
