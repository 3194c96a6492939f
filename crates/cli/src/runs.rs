//! Where default outputs go: `SUBDIFF_RUNS` if set (`cargo xtask` sets it to the workspace's
//! `runs/`), else `runs/` in the current folder.

use std::path::PathBuf;

/// `<runs>/<relative>`, for example `runs("train/rope")`.
pub fn runs(relative: &str) -> PathBuf {
    std::env::var_os("SUBDIFF_RUNS")
        .map_or_else(|| PathBuf::from("runs"), PathBuf::from)
        .join(relative)
}
