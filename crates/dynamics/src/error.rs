//! The crate's error type.

use std::fmt;

/// Why a simulation stopped being trustworthy.
#[derive(Debug, Clone, PartialEq)]
pub enum DivergenceCause {
    /// The control held a NaN or an infinity; the simulator was not stepped with it.
    NonFiniteControl,
    /// MuJoCo raised a warning (MuJoCo resets the data on a bad acceleration).
    Warning(&'static str),
    /// A keypoint or the gripper position became NaN or infinite.
    NonFiniteState,
}

impl fmt::Display for DivergenceCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFiniteControl => f.write_str("the control is NaN or infinite"),
            Self::Warning(name) => write!(f, "MuJoCo warning {name}"),
            Self::NonFiniteState => {
                f.write_str("the keypoints or the gripper became NaN or infinite")
            }
        }
    }
}

/// A simulation that diverged: where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// The control step (0-based) at which it happened: within the rollout for a
    /// [`RolloutPool`](crate::RolloutPool), since creation for a [`Simulator`](crate::Simulator).
    pub step: usize,
    /// What was detected.
    pub cause: DivergenceCause,
}

impl fmt::Display for Divergence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "diverged at control step {}: {}", self.step, self.cause)
    }
}

/// Errors of the dynamics crate.
#[derive(Debug, thiserror::Error)]
pub enum DynamicsError {
    /// MuJoCo rejected an MJCF model.
    #[error("{source_name}: MuJoCo could not load the model: {message}")]
    Load {
        /// The file path, or `<string>` for a model given as text.
        source_name: String,
        /// MuJoCo's own message.
        message: String,
    },
    /// The model lacks what this crate needs (the gripper mocap body, keypoint sites).
    #[error("{source_name}: {problem}")]
    Model {
        /// The file path, or `<string>`.
        source_name: String,
        /// What is missing or wrong.
        problem: String,
    },
    /// An invalid [`ControlConfig`](crate::ControlConfig) field.
    #[error("invalid control config: {0}")]
    Config(String),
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
    /// A [`PhysicsState`](crate::PhysicsState) restored into a model other than its own.
    #[error("the state belongs to another model (signature {got:#x}, expected {expected:#x})")]
    ForeignState {
        /// The model's signature.
        expected: u64,
        /// The state's signature.
        got: u64,
    },
    /// MuJoCo refused to restore a snapshot.
    #[error("cannot restore the state: {0}")]
    Restore(String),
    /// The simulation diverged.
    #[error("the simulation {0}")]
    Diverged(Divergence),
    /// MuJoCo could not allocate its data.
    #[error("MuJoCo could not allocate mjData: {0}")]
    Allocation(String),
    /// The worker threads could not be started.
    #[error("cannot start the rollout threads: {0}")]
    ThreadPool(String),
}

/// The crate's result type.
pub type Result<T, E = DynamicsError> = std::result::Result<T, E>;
