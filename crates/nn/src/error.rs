//! The crate's error type.

use std::path::PathBuf;

/// Errors of the nn crate.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// A tensor operation failed.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// A checkpoint file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A hyper-parameter out of its range.
    #[error("{0}")]
    Config(String),
    /// Tensors of shapes an op cannot take.
    #[error("{0}")]
    Shape(String),
    /// A checkpoint that is malformed, of another version, or of another model.
    #[error("{path}: {problem}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
}

/// The crate's result type.
pub type Result<T, E = NnError> = std::result::Result<T, E>;
