//! Integration tests of the tasks crate on real MuJoCo.

mod metric;
mod rope;
mod runner;
