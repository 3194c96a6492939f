#![doc = include_str!("../README.md")]

pub mod episodes;
pub mod provenance;
pub mod rows;
pub mod stats;
pub mod store;
pub mod table;
pub mod training;
pub mod variant;

pub use episodes::Episodes;
pub use store::Store;
pub use variant::{VARIANTS, Variant, planner, shipped_models};

/// Where default outputs go: `<SUBDIFF_RUNS>/<relative>` if the variable is set (`cargo
/// xtask` sets it to the workspace's `runs/`), else `runs/<relative>` in the current folder.
pub fn runs(relative: &str) -> std::path::PathBuf {
    std::env::var_os("SUBDIFF_RUNS")
        .map_or_else(
            || std::path::PathBuf::from("runs"),
            std::path::PathBuf::from,
        )
        .join(relative)
}
