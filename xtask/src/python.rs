//! `cargo xtask pytest`: the Python package's tests, in a virtual environment of the
//! workspace's (`target/python/venv`), after `pip install ./python[test]` there (maturin builds
//! `crates/python` in release; a rebuild with nothing changed takes seconds).

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};

use anyhow::{Context, Result};

/// The virtual environment the package is installed and tested in.
fn venv(root: &Path) -> PathBuf {
    root.join("target").join("python").join("venv")
}

/// Creates the virtual environment if needed, installs the package into it, runs pytest over
/// `python/tests` with `args`.
pub fn test(root: &Path, args: &[String]) -> Result<ExitStatus> {
    let venv = venv(root);
    let bin = venv.join("bin");
    if !bin.join("python").is_file() {
        let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        let status = Command::new(&python)
            .args(["-m", "venv"])
            .arg(&venv)
            .status()
            .with_context(|| format!("cannot run `{python} -m venv`"))?;
        if !status.success() {
            eprintln!(
                "error: `{python} -m venv {}` failed: install venv (Debian: apt install \
                 python3-venv) or set PYTHON",
                venv.display()
            );
            return Ok(status);
        }
    }
    let install = Command::new(bin.join("python"))
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ])
        .arg(format!("{}[test]", root.join("python").display()))
        .current_dir(root)
        .status()
        .context("cannot run pip in the package's virtual environment")?;
    if !install.success() {
        eprintln!("error: `pip install ./python[test]` failed (is PyPI reachable?)");
        return Ok(install);
    }
    // From the workspace's root, so that `subdiff` is the installed package, not python/subdiff.
    Command::new(bin.join("pytest"))
        .args(["-q", "python/tests"])
        .args(args)
        .current_dir(root)
        .status()
        .context("cannot run pytest in the package's virtual environment")
}
