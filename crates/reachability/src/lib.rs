//! The travel-time classifier (40 bins) and the soft-min reachability distance between object states.
//!
//! This crate is a placeholder in the workspace's crate graph; a later issue fills it.
#![warn(missing_docs)]
