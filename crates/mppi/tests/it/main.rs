//! Integration tests of the mppi crate: toy systems with known answers.

mod chain;
mod config;
mod goal_set;
mod lqr;
mod optimizer;
