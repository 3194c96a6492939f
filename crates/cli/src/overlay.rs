//! Config files read over a base file field by field: the training configs over
//! `default.toml`, the table's ablation configs over `planner.toml`.

use std::path::Path;

use anyhow::{Context, Result};
use serde::de::DeserializeOwned;

/// The config at `path` (`what` it is, for errors) read over `base`: a field the file does
/// not set is the base file's (an empty file is exactly the base), not the library's.
pub fn read_over<T: DeserializeOwned>(base: &Path, path: &Path, what: &str) -> Result<T> {
    let mut config = table(base)?;
    overlay(&mut config, table(path)?);
    config
        .try_into()
        .with_context(|| format!("{}: invalid {what}", path.display()))
}

fn table(path: &Path) -> Result<toml::Table> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("{}: invalid TOML", path.display()))
}

/// Writes `top` over `base`: tables merge key by key, any other value replaces.
fn overlay(base: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(below)), toml::Value::Table(above)) => overlay(below, above),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}
