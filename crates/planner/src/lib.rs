//! The Subgoal Diffuser system: subgoal generation, the MPC loop, the MPPI-alone planner and the baselines.
//!
//! This crate is a placeholder in the workspace's crate graph; a later issue fills it.
#![warn(missing_docs)]
