//! The crate's error type.

/// Errors of the reachability crate.
#[derive(Debug, thiserror::Error)]
pub enum ReachabilityError {
    /// A tensor operation, the optimiser or a checkpoint failed.
    #[error(transparent)]
    Nn(#[from] subdiff_nn::NnError),
    /// A tensor operation failed.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// An invalid configuration.
    #[error("invalid reachability config: {0}")]
    Config(String),
    /// A dataset or checkpoint that does not fit the model.
    #[error("{0}")]
    Mismatch(String),
}

/// The crate's result type.
pub type Result<T, E = ReachabilityError> = std::result::Result<T, E>;
