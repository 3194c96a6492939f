//! The crate's error type.

/// Errors of the planner crate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A planner config that cannot work (named field and value).
    #[error("planner config: {0}")]
    Config(String),
    /// A config file that cannot be read or parsed.
    #[error("{path}: {problem}")]
    ConfigFile {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The method needs trained models that were not given, or that do not fit the task.
    #[error("{0}")]
    Models(String),
    /// The simulator failed.
    #[error(transparent)]
    Dynamics(#[from] subdiff_dynamics::DynamicsError),
    /// MPPI failed.
    #[error(transparent)]
    Mppi(#[from] subdiff_mppi::MppiError),
    /// The diffuser failed.
    #[error(transparent)]
    Diffusion(#[from] subdiff_diffusion::DiffusionError),
    /// The reachability model failed.
    #[error(transparent)]
    Reachability(#[from] subdiff_reachability::ReachabilityError),
    /// A baseline's model failed.
    #[error(transparent)]
    Baseline(#[from] subdiff_baselines::BaselineError),
    /// A command that is not finite, and what gave it (MPPI, a policy, an inverse dynamics).
    #[error("{by} gave a non-finite command {command:?}")]
    NonFiniteCommand {
        /// What gave it.
        by: &'static str,
        /// The command.
        command: [f64; 3],
    },
    /// A generated chain holds a non-finite value.
    #[error("the generated chain holds a non-finite value (level {level})")]
    NonFinite {
        /// The level sampled.
        level: usize,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
