//! Integration tests of the tasks crate on real MuJoCo.

mod collect;
mod fit;
mod metric;
mod notebook;
mod rope;
mod runner;
mod statistics;
