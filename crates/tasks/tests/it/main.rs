//! Integration tests of the tasks crate on real MuJoCo.

mod collect;
mod metric;
mod rope;
mod runner;
