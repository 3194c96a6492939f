//! The rope and notebook tasks: models, start/goal test sets, the metric, the random policy and the episode runner.
//!
//! This crate is a placeholder in the workspace's crate graph; a later issue fills it.
#![warn(missing_docs)]
