//! The Subgoal Diffuser system (the paper's Method section, 4.1 to 4.3): subgoal chains
//! generated coarse to fine, refined until every subgoal is reachable, tracked by MPPI with
//! the goal-set cost and regenerated every 10 control steps; MPPI alone and the control rows.
//!
//! - [`SubgoalGenerator`]: the level loop (redistribution by d̂, [`Resolution`]) over a
//!   [`LevelSampler`] (the trained diffuser, or the [`StraightLine`]) and a [`Reachability`]
//!   estimate;
//! - [`ChainTracker`]: MPPI over the remaining chain, rollouts in MuJoCo
//!   ([`GoalSetRollouts`]); [`MppiPlanner`] is it with the goal alone;
//! - [`SubgoalPlanner`]: a [`SubgoalSource`] (the generator, the [`Oracle`], or the
//!   [`RecedingHorizon`]: chains over the episode's time, the ablation's) regenerating the
//!   chain on a schedule, the tracker following it: a [`subdiff_tasks::Planner`];
//! - the learned baselines in closed loop, their actions straight to the simulator:
//!   [`PolicyPlanner`] (Diffusion Policy) and [`DecisionPlanner`] (Decision Diffuser);
//! - [`PlannerConfig`] (TOML) and [`Method`], whose one factory builds every planner;
//! - [`chain_quality`]: generated chains against held-out dataset trajectories.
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

mod chain;
mod config;
mod decision_planner;
mod error;
mod generator;
mod layers;
mod level_sampler;
mod method;
mod mppi_planner;
mod policy_planner;
mod quality;
mod reach;
mod receding;
mod redistribution;
mod resolution;
mod rollout_cost;
mod source;
mod stream;
mod subgoal_planner;
mod tracker;

pub use chain::Generated;
pub use config::PlannerConfig;
pub use decision_planner::DecisionPlanner;
pub use error::{Error, Result};
pub use generator::{GeneratorConfig, Selection, SubgoalGenerator};
pub use layers::{
    Now, OldField, chosen_config_files, read_layers, read_layers_with_old, read_planner_layers,
};
pub use level_sampler::{DiffuserSampler, LevelSampler, StraightLine};
pub use method::{Method, Models};
pub use mppi_planner::MppiPlanner;
pub use policy_planner::PolicyPlanner;
pub use quality::{
    ChainScores, QualityRow, ShapeReference, Truncation, chain_quality, truncations,
};
pub use reach::{Reachability, largest, segment_distances};
pub use receding::RecedingHorizon;
pub use redistribution::redistributed_positions;
pub use resolution::Resolution;
pub use rollout_cost::GoalSetRollouts;
pub use source::{GeneratorSource, Oracle, SubgoalSource};
pub use subgoal_planner::SubgoalPlanner;
pub use tracker::ChainTracker;
