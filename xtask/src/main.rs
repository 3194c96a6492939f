//! The developer's runner. `cargo xtask help` lists the commands.
//!
//! xtask links no MuJoCo itself: each command that needs it runs `setup` first, then cargo,
//! whose workspace configuration finds the library in `.mujoco/lib`.

mod apt;
mod bench_levels;
mod browser;
mod levels;
mod mujoco;
mod python;
mod slurm;

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};

use anyhow::{Context, Result, bail};
use levels::Build;

const HELP: &str = "\
cargo xtask <command> [args...]

Commands of the workspace:
  setup             fetch MuJoCo 3.17.0 into .mujoco/lib (idempotent)
  test [args]       setup, then `cargo test --workspace [args]` at the default kernel level
                    (x86-64-v3 on every x86-64 CPU); without args, on a CPU with AVX-512 the
                    kernel probe of x86-64-v4 against x86-64-v3 (within a tolerance), then
                    pytest, report-check and slurm-check
  test --kernels x86-64-v4 [args]
                    `cargo test --workspace [args]` built with gemm's AVX-512 kernels (in
                    target/x86-64-v4): x86-64-v4 on a CPU with AVX-512
  pytest [args]     the Python package's tests: `pip install ./python[test]` into
                    target/python/venv, then `pytest python/tests [args]` there
  report-check [--screenshot FILE]
                    a short eval's report.html in headless Chromium (DevTools): no console
                    error at two steps set through the URL fragment, different drawings
  bench [args]      setup, then every criterion benchmark (`cargo bench --workspace [args]`),
                    then the Python peers (mujoco.rollout, PyTorch, pytorch_mppi); prints the CPU
                    and the kernel level, then the side-by-side tables; both sides on the AVX2
                    level (PyTorch through ATEN_CPU_CAPABILITY=avx2), with --kernels x86-64-v4
                    both on AVX-512 where the CPU has it
  bench-levels [--rounds N] [args]
                    on a CPU with AVX-512: `cargo bench [args]` at x86-64-v3 and x86-64-v4
                    in turn, N rounds (3), then each benchmark's median at both and v3 / v4
  slurm-check       a throwaway single-node Slurm cluster on this machine (Debian's slurm-wlm
                    and munge, installed if missing): the quick table and a small collection
                    through scripts/slurm/ in array tasks, a task cancelled and resubmitted,
                    each byte for byte the single-process run; daemons stopped at the end
  help              this text

Commands of the `subdiff` binary (setup, then its release build, with gemm's AVX-512
kernels in target/x86-64-v4 for `--kernels x86-64-v4`; `cargo xtask <command> --help` for
the options):
  demo              run the Subgoal Diffuser on one test pair (the rope's; --task notebook) and plot it
  collect           collect the random-policy dataset of a task
  merge             merge dataset shards of one collection run
  coverage          how near a dataset's states come to a task's test goals
  train             train the reachability model and the subgoal diffuser (resumes a run)
  sample            sample subgoal chains from a trained diffuser and measure them
  export            export a training run's models for inference
  migrate           record the task and model fingerprint in checkpoints saved without them
  eval              run a method on a task's test pairs and report the paper's metric
  table             the paper's Table 1: methods × tasks × test sets × seeds (or a shard),
                    rows kept in results/table/, table.md rebuilt from them
  testset           regenerate a task's test pairs by simulation
  account           where a method's notebook episodes end, from their kept records

Paths given to a command resolve against the folder you run it from; default paths against
the workspace (runs/ for outputs, assets/ for models, configs and test sets).

Environment:
  SUBDIFF_MUJOCO_DIR  use an existing MuJoCo 3.17.0 (a folder holding libmujoco.so.3.17.0)
  PYTHON              the interpreter whose pip fetches the wheel (default: python3)
  SUBDIFF_ASSETS      the assets folder (default: the workspace's assets/)
  SUBDIFF_RUNS        the folder of default outputs (default: the workspace's runs/)
  SUBDIFF_KERNELS     the kernel level where --kernels is not given: x86-64-v3 (the default
                      on every x86-64 CPU) or x86-64-v4 (AVX-512: faster, other last bits)
";

/// The `subdiff` binary's commands (run through its release build).
const SUBDIFF_COMMANDS: [&str; 12] = [
    "demo", "collect", "merge", "coverage", "train", "sample", "export", "migrate", "eval",
    "table", "testset", "account",
];

fn main() {
    match run() {
        Ok(status) if status.success() => {}
        // What failed has said why: pass its exit code on, adding nothing.
        Ok(status) => std::process::exit(exit_code(status)),
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::exit(1);
        }
    }
}

/// The exit code of `status`, a signal's as the shells report it (128 + the signal).
fn exit_code(status: ExitStatus) -> i32 {
    use std::os::unix::process::ExitStatusExt;
    status
        .code()
        .or_else(|| status.signal().map(|signal| 128 + signal))
        .unwrap_or(1)
}

fn run() -> Result<ExitStatus> {
    let mut args = std::env::args().skip(1);
    let command = args.next().unwrap_or_else(|| "help".into());
    let rest: Vec<String> = args.collect();
    let root = workspace_root();
    match command.as_str() {
        "help" | "-h" | "--help" => {
            print!("{HELP}");
            Ok(ExitStatus::default())
        }
        "setup" => mujoco::setup(&root).map(|()| ExitStatus::default()),
        "test" => {
            mujoco::setup(&root)?;
            let build = Build::asked(&rest)?;
            let rest = levels::without_flag(&rest);
            println!("test: matrix products on {}", build.level());
            let status = build.cargo(&root, &["test", "--workspace"], &rest)?;
            if !status.success() || !rest.is_empty() || build != Build::Default {
                return Ok(status);
            }
            // The opt-in level, where this CPU has it: its kernels run and agree with the
            // default's within a tolerance (their last bits differ).
            if levels::cpu_has_avx512() {
                println!(
                    "test: the kernel probe at {} against {}",
                    Build::Avx512.level(),
                    Build::Default.level()
                );
                let status = levels::check_avx512(&root)?;
                if !status.success() {
                    return Ok(status);
                }
            } else {
                println!("test: this CPU has no AVX-512: x86-64-v4 was not checked");
            }
            let status = python::test(&root, &[])?;
            if !status.success() {
                return Ok(status);
            }
            let status = browser::check(&root, &[])?;
            if !status.success() {
                return Ok(status);
            }
            // The Slurm scripts through a real single-node cluster (about 5 minutes here).
            let status = build_subdiff(&root, Build::Default)?;
            if !status.success() {
                return Ok(status);
            }
            slurm::check(&root).map(|()| ExitStatus::default())
        }
        "bench-levels" => {
            mujoco::setup(&root)?;
            bench_levels::run(&root, &rest)
        }
        "slurm-check" => {
            let status = build_subdiff(&root, Build::Default)?;
            if !status.success() {
                return Ok(status);
            }
            slurm::check(&root).map(|()| ExitStatus::default())
        }
        "report-check" => {
            mujoco::setup(&root)?;
            browser::check(&root, &rest)
        }
        "pytest" => {
            mujoco::setup(&root)?;
            python::test(&root, &rest)
        }
        "bench" => {
            mujoco::setup(&root)?;
            let began = std::time::SystemTime::now();
            let build = Build::asked(&rest)?;
            let rest = levels::without_flag(&rest);
            println!(
                "bench: {}; matrix products on {}",
                levels::cpu_model(),
                build.level()
            );
            let status = build.cargo(&root, &["bench", "--workspace"], &rest)?;
            if !status.success() {
                return Ok(status);
            }
            peers(&root, &build.target(&root).join("criterion"), began, build)
        }
        command if SUBDIFF_COMMANDS.contains(&command) => {
            let build = Build::asked(&rest)?;
            let status = build_subdiff(&root, build)?;
            if !status.success() {
                return Ok(status);
            }
            subdiff(&root, build, command, &rest)
        }
        other => bail!("unknown command `{other}`; `cargo xtask help` lists the commands"),
    }
}

/// Fetches MuJoCo if missing and builds the release `subdiff` as `build`: cargo's status.
fn build_subdiff(root: &Path, build: Build) -> Result<ExitStatus> {
    mujoco::setup(root)?;
    build.cargo(
        root,
        &["build", "--quiet", "--release", "--package", "subdiff-cli"],
        &[],
    )
}

/// Runs the release `subdiff` of `build` in the caller's folder (so that the paths they give
/// resolve there), its default outputs in the workspace's runs/ unless SUBDIFF_RUNS says
/// otherwise. It checks the level it was asked for itself (`--kernels`, SUBDIFF_KERNELS).
fn subdiff(root: &Path, build: Build, command: &str, args: &[String]) -> Result<ExitStatus> {
    let binary = build.target(root).join("release").join("subdiff");
    let mut child = Command::new(&binary);
    child.arg(command).args(args);
    if std::env::var_os("SUBDIFF_RUNS").is_none() {
        child.env("SUBDIFF_RUNS", root.join("runs"));
    }
    child
        .status()
        .with_context(|| format!("cannot run {}", binary.display()))
}

/// Runs the Python peers of the benchmarks (MuJoCo's rollout, PyTorch's train step,
/// pytorch_mppi's MPPI command), each printing its side-by-side table against the criterion
/// results in `criterion` written since `began` (older ones are refused as stale); PyTorch
/// capped at AVX2 unless `build` is the AVX-512 one, so that both sides run one level.
fn peers(
    root: &Path,
    criterion: &Path,
    began: std::time::SystemTime,
    build: Build,
) -> Result<ExitStatus> {
    let since = began
        .duration_since(std::time::UNIX_EPOCH)
        .context("the clock is before 1970")?
        .as_secs();
    let script = root.join("benches").join("peer").join("run.sh");
    for peer in ["rollout", "unet_train", "scene_encoders", "python_mppi"] {
        let mut command = Command::new("bash");
        if build == Build::Default {
            command.env("ATEN_CPU_CAPABILITY", "avx2");
        }
        let status = command
            .arg(&script)
            .arg(peer)
            .arg("--criterion")
            .arg(criterion)
            .arg("--since")
            .arg(since.to_string())
            .current_dir(root)
            .status()
            .with_context(|| format!("cannot run {}", script.display()))?;
        if !status.success() {
            return Ok(status);
        }
    }
    Ok(ExitStatus::default())
}

/// Runs `cargo <fixed> <extra>` in the workspace; its status.
pub fn cargo(root: &Path, fixed: &[&str], extra: &[String]) -> Result<ExitStatus> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    Command::new(&cargo)
        .args(fixed)
        .args(extra)
        .current_dir(root)
        .status()
        .with_context(|| format!("cannot run {cargo}"))
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives one level below the workspace root")
        .to_path_buf()
}

#[cfg(test)]
mod tests {
    use std::os::unix::process::ExitStatusExt;

    use super::*;

    #[test]
    fn exit_codes_pass_through_and_signals_become_128_plus_the_signal() {
        // Raw wait statuses: an exit code in the second byte, a signal in the first.
        assert_eq!(exit_code(ExitStatus::from_raw(2 << 8)), 2);
        assert_eq!(exit_code(ExitStatus::from_raw(101 << 8)), 101);
        assert_eq!(exit_code(ExitStatus::from_raw(9)), 137);
    }

    #[test]
    fn the_help_lists_every_subdiff_command() {
        for command in SUBDIFF_COMMANDS {
            assert!(HELP.contains(&format!("\n  {command} ")), "{command}");
        }
    }
}
