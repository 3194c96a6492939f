//! The manipulation tasks of the Subgoal Diffuser's experiments (rope, notebook): models,
//! start/goal test sets, the metric, the [`Planner`] trait, the episode runner, and the
//! random policy that collects the offline dataset.
//!
//! - [`Task`]: the model, the episode limit, seeded starts and scenes, success checks;
//!   [`RopeTask`] (200 steps) and [`NotebookTask`] (350 steps);
//! - [`TestSet`]: 10 start/goal pairs per task in `assets/testsets/`, each goal produced by a
//!   scripted gripper motion ([`Script`]) whose replay reaches it;
//! - [`metric::distance_cm`]: the norm of the stacked keypoint difference, in cm;
//! - [`run_episode`]: a [`Planner`] in closed loop, recording the metric at every step;
//! - [`collect`]: the random-policy dataset, resumable and shardable.
//!
//! ```
//! use subdiff_dynamics::Simulator;
//! use subdiff_tasks::{RopeTask, Task, TestSet, metric::distance_cm};
//!
//! let task = RopeTask::new()?;
//! let set = TestSet::read(task.test_set_path(), &task)?;
//! let pair = &set.pairs[0]; // the circle
//! let episode = task.episode(pair)?;
//! let mut sim = Simulator::new(task.model())?;
//! sim.restore(&episode.start)?;
//! let far = distance_cm(&sim.observe().stacked_keypoints(), &episode.goal);
//! pair.goal_script.play(&pair.name, &mut sim, task.episode_limit())?;
//! let near = distance_cm(&sim.observe().stacked_keypoints(), &episode.goal);
//! assert!(far > 40.0 && near < 1.0);
//! # Ok::<(), subdiff_tasks::TaskError>(())
//! ```
#![warn(missing_docs)]

mod collect;
mod error;
pub mod metric;
mod notebook;
mod pair;
mod placement;
mod planner;
mod random_policy;
mod rope;
mod runner;
mod script;
mod task;
mod testset;

pub use collect::{CollectPlan, collect, coverage, parts_dir};
pub use error::{PlannerError, Result, TaskError};
pub use notebook::NotebookTask;
pub use pair::{ObstaclePose, TestPair};
pub use placement::{Placement, closes_on_table, hinge_from_closed};
pub use planner::{Generation, PlanStep, Planner};
pub use random_policy::{RandomPolicyConfig, collect_trajectory};
pub use rope::{ROPE_LENGTH, RopeTask};
pub use runner::{
    EpisodeRecord, ObstacleMeasures, StepRecord, run_episode, run_episode_with_progress,
};
pub use script::{Aabb, MAX_START_STEPS, REACH_MARGIN, Script};
pub use task::{Check, Episode, Joint, Outcome, Surface, Task, assets_dir};
pub use testset::TestSet;

/// The task called `name`.
pub fn task_by_name(name: &str) -> Result<Box<dyn Task>> {
    match name {
        "rope" => Ok(Box::new(RopeTask::new()?)),
        "notebook" => Ok(Box::new(NotebookTask::new()?)),
        other => Err(TaskError::UnknownTask(other.to_string())),
    }
}
