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
    /// A tensor that a model, an optimiser or an average restores from a checkpoint is
    /// missing or unfit.
    #[error("tensor `{name}` {problem}")]
    Saved {
        /// The tensor's name in the checkpoint.
        name: String,
        /// What is wrong with it.
        problem: SavedProblem,
    },
    /// A checkpoint's `[config]` that is not the model's config.
    #[error("config: {0}")]
    SavedConfig(String),
    /// A checkpoint that is malformed, of another version, or of another model.
    #[error("{path}: {problem}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
}

/// What is wrong with a saved tensor.
#[derive(Debug, Clone, PartialEq)]
pub enum SavedProblem {
    /// It is not in the checkpoint.
    Missing,
    /// It has another shape.
    Shape {
        /// Its shape in the checkpoint.
        found: Vec<usize>,
        /// The shape wanted.
        expected: Vec<usize>,
    },
    /// Its values cannot be what it stands for (the problem).
    Malformed(String),
}

impl std::fmt::Display for SavedProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Missing => write!(f, "is missing"),
            Self::Shape { found, expected } => {
                write!(f, "has shape {found:?}, expected {expected:?}")
            }
            Self::Malformed(problem) => write!(f, "{problem}"),
        }
    }
}

impl NnError {
    /// The tensor `name` is not in the checkpoint.
    pub fn missing(name: &str) -> Self {
        Self::Saved {
            name: name.to_string(),
            problem: SavedProblem::Missing,
        }
    }

    /// Refuses the tensor `name`, there as `found`, unless it has shape `expected`.
    pub fn check_shape(name: &str, found: &[usize], expected: &[usize]) -> Result<()> {
        if found == expected {
            return Ok(());
        }
        Err(Self::Saved {
            name: name.to_string(),
            problem: SavedProblem::Shape {
                found: found.to_vec(),
                expected: expected.to_vec(),
            },
        })
    }

    /// The tensor `name` holds values it cannot (`problem`).
    pub fn malformed(name: &str, problem: impl std::fmt::Display) -> Self {
        Self::Saved {
            name: name.to_string(),
            problem: SavedProblem::Malformed(problem.to_string()),
        }
    }
}

/// The crate's result type.
pub type Result<T, E = NnError> = std::result::Result<T, E>;
