//! The sampling-based MPC optimiser (MPPI) with the paper's goal-set cost; usable alone with any batched dynamics.
//!
//! This crate is a placeholder in the workspace's crate graph; a later issue fills it.
#![warn(missing_docs)]
