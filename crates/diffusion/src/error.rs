//! The crate's error type.

/// Errors of the diffusion crate.
#[derive(Debug, thiserror::Error)]
pub enum DiffusionError {
    /// A tensor operation failed.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// Parameters, optimiser or checkpoint failed.
    #[error(transparent)]
    Nn(#[from] subdiff_nn::NnError),
    /// An invalid configuration.
    #[error("invalid diffusion config: {0}")]
    Config(String),
    /// Inputs of the wrong shape.
    #[error("{0}")]
    Shape(String),
}

/// The crate's result type.
pub type Result<T, E = DiffusionError> = std::result::Result<T, E>;
