//! The developer's runner. `cargo xtask help` lists the commands.
//!
//! xtask links no MuJoCo itself: each command that needs it runs `setup` first, then cargo,
//! whose workspace configuration finds the library in `.mujoco/lib`.

mod mujoco;

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

const HELP: &str = "\
cargo xtask <command> [args...]

Commands:
  setup             fetch MuJoCo 3.17.0 into .mujoco/lib (idempotent)
  test [args]       setup, then `cargo test --workspace [args]`
  bench [args]      setup, then every criterion benchmark (`cargo bench --workspace [args]`),
                    then the Python peers (mujoco.rollout, PyTorch); prints the side-by-side
                    tables
  <other> [args]    setup, then the `subdiff` binary (release build): demo, collect,
                    merge, coverage, train, sample, export, eval, testset;
                    `cargo xtask <other> --help` for its options
  help              this text

Environment:
  SUBDIFF_MUJOCO_DIR  use an existing MuJoCo 3.17.0 (a folder holding libmujoco.so.3.17.0)
  PYTHON              the interpreter whose pip fetches the wheel (default: python3)
";

fn main() {
    if let Err(err) = run() {
        eprintln!("error: {err:#}");
        std::process::exit(1);
    }
}

fn run() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let command = args.next().unwrap_or_else(|| "help".into());
    let rest: Vec<String> = args.collect();
    let root = workspace_root();
    match command.as_str() {
        "help" | "-h" | "--help" => {
            print!("{HELP}");
            Ok(())
        }
        "setup" => mujoco::setup(&root),
        "test" => {
            mujoco::setup(&root)?;
            cargo(&root, &["test", "--workspace"], &rest)
        }
        "bench" => {
            mujoco::setup(&root)?;
            cargo(&root, &["bench", "--workspace"], &rest)?;
            peers(&root)
        }
        _ => {
            mujoco::setup(&root)?;
            let mut cli_args = vec![command];
            cli_args.extend(rest);
            cargo(
                &root,
                &[
                    "run",
                    "--quiet",
                    "--release",
                    "--package",
                    "subdiff-cli",
                    "--",
                ],
                &cli_args,
            )
        }
    }
}

/// Runs the Python peers of the benchmarks (MuJoCo's rollout, PyTorch's train step), each
/// printing its side-by-side table.
fn peers(root: &Path) -> Result<()> {
    let script = root.join("benches").join("peer").join("run.sh");
    for peer in ["rollout", "unet_train"] {
        let status = Command::new("bash")
            .arg(&script)
            .arg(peer)
            .current_dir(root)
            .status()
            .with_context(|| format!("cannot run {}", script.display()))?;
        if !status.success() {
            bail!("{} {peer} failed ({status})", script.display());
        }
    }
    Ok(())
}

/// Runs `cargo <fixed> <extra>` in the workspace and fails when it fails.
fn cargo(root: &Path, fixed: &[&str], extra: &[String]) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(&cargo)
        .args(fixed)
        .args(extra)
        .current_dir(root)
        .status()
        .with_context(|| format!("cannot run {cargo}"))?;
    if !status.success() {
        bail!("`cargo {}` failed ({status})", fixed.join(" "));
    }
    Ok(())
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives one level below the workspace root")
        .to_path_buf()
}
