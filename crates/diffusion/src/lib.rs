//! The coarse-to-fine subgoal diffuser: noise schedule, temporal U-Net, level encoder, training and samplers.
//!
//! This crate is a placeholder in the workspace's crate graph; a later issue fills it.
#![warn(missing_docs)]
