//! `cargo xtask pytest`: the Python package's tests, in a virtual environment of the
//! workspace's (`target/python/venv`), after `pip install ./python[test]` there (maturin builds
//! `crates/python` in release; a rebuild with nothing changed takes seconds). The environments'
//! frames render on OSMesa: Debian's `libosmesa6` is installed first if missing.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};

use anyhow::{Context, Result, ensure};

/// The virtual environment the package is installed and tested in.
fn venv(root: &Path) -> PathBuf {
    root.join("target").join("python").join("venv")
}

/// Makes sure `libOSMesa.so.8` (software OpenGL, for offscreen rendering) is installed:
/// through apt when missing and running as root, else an error saying what to install.
fn ensure_osmesa() -> Result<()> {
    let installed = || {
        Command::new("ldconfig")
            .arg("-p")
            .output()
            .is_ok_and(|out| String::from_utf8_lossy(&out.stdout).contains("libOSMesa.so.8"))
    };
    if installed() {
        return Ok(());
    }
    crate::apt::install("libosmesa6")?;
    ensure!(
        installed(),
        "libOSMesa.so.8 is missing after installing libosmesa6"
    );
    Ok(())
}

/// Creates the virtual environment if needed, installs the package into it, runs pytest over
/// `python/tests` with `args`.
pub fn test(root: &Path, args: &[String]) -> Result<ExitStatus> {
    ensure_osmesa()?;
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
