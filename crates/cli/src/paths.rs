//! Output paths, checked before the work that fills them.

use std::path::Path;

use anyhow::{Context, Result};

/// Checks, before the work that fills it, that `--out` names a file (`what` it will hold)
/// and not a folder, and creates the folder it goes in.
pub fn prepare_output_file(path: &Path, what: &str) -> Result<()> {
    anyhow::ensure!(
        !path.is_dir(),
        "{}: a folder; --out takes the {what}'s file path",
        path.display()
    );
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    Ok(())
}
