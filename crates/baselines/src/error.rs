//! The crate's error type.

/// Errors of the baselines.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    /// A tensor operation failed.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// Parameters, optimiser or checkpoint failed.
    #[error(transparent)]
    Nn(#[from] subdiff_nn::NnError),
    /// The network or the diffusion process failed.
    #[error(transparent)]
    Diffusion(#[from] subdiff_diffusion::DiffusionError),
    /// An invalid configuration, or a checkpoint that does not match its model.
    #[error("{0}")]
    Config(String),
    /// Inputs of the wrong shape.
    #[error("{0}")]
    Shape(String),
}

/// The crate's result type.
pub type Result<T, E = BaselineError> = std::result::Result<T, E>;
