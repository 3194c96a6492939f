//! The crate's error type.

use std::path::PathBuf;

/// Errors of the dataset crate.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file that is not a valid dataset of this format.
    #[error("{path}: {problem}")]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        problem: String,
    },
    /// A trajectory or dataset that does not fit the schema.
    #[error("{0}")]
    Invalid(String),
}

/// The crate's result type.
pub type Result<T, E = DatasetError> = std::result::Result<T, E>;
