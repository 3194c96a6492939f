//! Signed distance functions of a scene: primitives, unions and a voxel grid with gradients.
//!
//! This crate is a placeholder in the workspace's crate graph; a later issue fills it.
#![warn(missing_docs)]
