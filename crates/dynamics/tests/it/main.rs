//! Integration tests of the dynamics crate, on real MuJoCo. One binary, one module per topic.

mod common;
mod divergence;
mod fit;
mod loading;
mod readout;
mod rollout;
mod scene;
mod state;
