//! The manipulation tasks of the Subgoal Diffuser's experiments (rope, notebook): models,
//! start/goal test sets, the metric, the [`Planner`] trait and the episode runner.
#![warn(missing_docs)]

mod collect;
mod error;
pub mod metric;
mod notebook;
mod planner;
mod random_policy;
mod rope;
mod runner;
mod script;
mod task;
mod testset;

pub use collect::{CollectPlan, collect, coverage, parts_dir};
pub use error::{Result, TaskError};
pub use notebook::NotebookTask;
pub use planner::{PlanStep, Planner};
pub use random_policy::{RandomPolicyConfig, collect_trajectory};
pub use rope::{ROPE_LENGTH, RopeTask};
pub use runner::{EpisodeRecord, run_episode};
pub use script::Script;
pub use task::{Aabb, Check, Episode, Outcome, Task, assets_dir, task_by_name};
pub use testset::{TestPair, TestSet};
