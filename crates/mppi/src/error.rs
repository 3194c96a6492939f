//! The crate's error type.

/// An error from the caller's batched dynamics and cost.
pub type EvalError = Box<dyn std::error::Error + Send + Sync>;

/// Errors of the mppi crate.
#[derive(Debug, thiserror::Error)]
pub enum MppiError {
    /// An invalid configuration field.
    #[error("invalid MPPI config: {0}")]
    Config(String),
    /// The caller's dynamics or cost failed.
    #[error("evaluating the sampled controls failed: {0}")]
    Evaluation(EvalError),
    /// Every sample's cost was NaN or infinite (for example, every rollout diverged).
    #[error("all {samples} sampled control sequences have a non-finite cost")]
    AllSamplesInfeasible {
        /// K.
        samples: usize,
    },
    /// A buffer of the wrong length.
    #[error("{name} has {got} values, expected {expected}")]
    Shape {
        /// The argument.
        name: &'static str,
        /// Values expected.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// An invalid subgoal chain.
    #[error("invalid subgoal chain: {0}")]
    Chain(String),
}

/// The crate's result type.
pub type Result<T, E = MppiError> = std::result::Result<T, E>;
