//! The crate's error type.

use std::path::PathBuf;

/// Errors of the sdf crate.
#[derive(Debug, thiserror::Error)]
pub enum SdfError {
    /// A scene file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A scene file is not valid TOML for a scene.
    #[error("{path}: {message}")]
    Parse {
        /// The file, or `<string>`.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// A shape or grid with impossible parameters.
    #[error("invalid {what}: {problem}")]
    Invalid {
        /// The shape or grid (for example `shape 2 (box)`).
        what: String,
        /// What is wrong.
        problem: String,
    },
}

/// The crate's result type.
pub type Result<T, E = SdfError> = std::result::Result<T, E>;
