//! What the binary's tests share: running `subdiff` from the repository's root.

use std::path::Path;
use std::process::{Command, Output};

/// Runs subdiff from the repository's root with `env` set.
pub fn subdiff_with_env(args: &[&str], dir: &Path, env: &[(&str, &Path)]) -> Output {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    Command::new(env!("CARGO_BIN_EXE_subdiff"))
        .args(args)
        .current_dir(root)
        .env("NO_COLOR", "1")
        .envs(env.iter().copied())
        .output()
        .unwrap_or_else(|e| panic!("cannot run subdiff in {}: {e}", dir.display()))
}

/// Its standard output, then its standard error.
pub fn text(output: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}
