#![doc = include_str!("../README.md")]

pub mod curve;
pub mod episode_plot;
pub mod page;
pub mod results;
mod style;
pub mod table;

use std::path::Path;

use anyhow::{Context, Result};

/// Writes `bytes` to `path` whole or not at all ([`subdiff_files::write`]), an error naming it.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    subdiff_files::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}
