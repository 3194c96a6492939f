//! Debian packages the tests need beyond Rust and Python (OSMesa, Chromium), installed through
//! apt by the project's own commands.

use std::process::Command;

use anyhow::{Result, bail};

/// Installs a Debian package through apt (updating the index if the first try fails), as
/// root; an error saying what to install otherwise.
pub fn install(package: &str) -> Result<()> {
    let root = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|out| out.stdout.trim_ascii() == b"0");
    if !root {
        bail!("this needs Debian's {package}: sudo apt install {package}");
    }
    eprintln!("installing {package} (Debian)");
    let apt = |args: &[&str]| {
        Command::new("apt-get")
            .args(args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .is_ok_and(|status| status.success())
    };
    let install = ["install", "-y", "-q", "--no-install-recommends", package];
    if !(apt(&install) || (apt(&["update", "-q"]) && apt(&install))) {
        bail!("`apt-get install {package}` failed: install it by hand");
    }
    Ok(())
}
