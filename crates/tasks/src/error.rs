//! The crate's error type.

use std::path::PathBuf;

/// Errors of the tasks crate.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// A dataset could not be built, read or written.
    #[error(transparent)]
    Dataset(#[from] subdiff_dataset::DatasetError),
    /// The simulator failed (a model that does not load, a diverged episode).
    #[error(transparent)]
    Dynamics(#[from] subdiff_dynamics::DynamicsError),
    /// A test-set file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A test-set file that is malformed or belongs to another task.
    #[error("{path}: {problem}")]
    TestSet {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// A scripted gripper motion that cannot be played within the episode limit.
    #[error("script `{name}`: {problem}")]
    Script {
        /// The pair or script.
        name: String,
        /// What is wrong.
        problem: String,
    },
    /// No task has this name.
    #[error("unknown task `{0}` (known: rope, notebook)")]
    UnknownTask(String),
    /// The planner failed during an episode.
    #[error("planner {planner} at step {step}: {source}")]
    Planner {
        /// The planner's name.
        planner: String,
        /// The control step (0 for a failed reset).
        step: usize,
        /// What went wrong.
        #[source]
        source: PlannerError,
    },
}

/// A planner's failure: any error, kept as the source of [`TaskError::Planner`].
pub type PlannerError = Box<dyn std::error::Error + Send + Sync>;

/// The crate's result type.
pub type Result<T, E = TaskError> = std::result::Result<T, E>;
