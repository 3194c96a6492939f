//! The SIMD levels the matrix products can run on here (crates/nn/src/simd.rs): the CPU's own,
//! and, on a CPU with AVX-512, the AVX2 level that a build with `--cfg subdiff_no_avx512` runs.
//! Such a build goes to its own target folder, so that switching levels rebuilds nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};

use anyhow::{Context, Result};

/// The crates whose tests train, sample or run networks in closed loop, whose outcomes hang
/// on trained bits: `cargo xtask test` runs them on each level. The others (MuJoCo, MPPI, the
/// SDF, the file formats, the command line's bookkeeping) run no matrix product whose bits
/// their outcomes depend on, and a second build of the whole workspace would cost CI about 32
/// minutes of its 90.
pub const NETWORK_CRATES: [&str; 5] = [
    "subdiff-nn",
    "subdiff-diffusion",
    "subdiff-reachability",
    "subdiff-baselines",
    "subdiff-planner",
];

/// The flag of `test` and `bench` that runs them on the AVX2 level.
pub const NO_AVX512: &str = "--no-avx512";

/// Whether this CPU has AVX-512: then the default build and the capped one run different
/// kernels.
pub fn cpu_has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The CPU's model name and core count, from /proc/cpuinfo (`unknown CPU` elsewhere).
pub fn cpu_model() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = info
        .lines()
        .find_map(|line| {
            let (key, value) = line.split_once(':')?;
            (key.trim() == "model name").then(|| value.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{model}, {cores} cores")
}

/// The level a build runs on this CPU: `capped` for a `--no-avx512` build.
pub fn level(capped: bool) -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if !capped && cpu_has_avx512() {
            return "x86-64-v4 (AVX-512)";
        }
        if std::arch::is_x86_feature_detected!("fma") {
            return "x86-64-v3 (AVX2 and FMA)";
        }
    }
    let _ = capped;
    "scalar"
}

/// The target folder of the capped build.
pub fn capped_target(root: &Path) -> PathBuf {
    root.join("target").join("no-avx512")
}

/// Runs `cargo <fixed> <extra>` built without gemm's AVX-512 kernels, in its own target
/// folder. The rustflags add to the workspace's (cargo joins config arrays), with an rpath to
/// `.mujoco/lib` from one folder deeper.
pub fn cargo_capped(root: &Path, fixed: &[&str], extra: &[String]) -> Result<ExitStatus> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let flags = r#"target.x86_64-unknown-linux-gnu.rustflags=["--cfg", "subdiff_no_avx512", "-C", "link-arg=-Wl,-rpath,$ORIGIN/../../../../.mujoco/lib"]"#;
    Command::new(&cargo)
        .args(fixed)
        .arg("--config")
        .arg(flags)
        .args(extra)
        // Through the environment rather than --target-dir: criterion reads it too, and so
        // writes the capped run's results beside its build, not over the default build's.
        .env("CARGO_TARGET_DIR", capped_target(root))
        .current_dir(root)
        .status()
        .with_context(|| format!("cannot run {cargo}"))
}

/// Splits `flag` out of `args`: whether it was there, and the rest.
pub fn take_flag(args: &[String], flag: &str) -> (bool, Vec<String>) {
    let rest: Vec<String> = args.iter().filter(|a| *a != flag).cloned().collect();
    (rest.len() < args.len(), rest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flag_is_taken_out_wherever_it_is() {
        let args: Vec<String> = ["-p", "subdiff-nn", NO_AVX512, "--", "x"]
            .map(String::from)
            .into();
        let (found, rest) = take_flag(&args, NO_AVX512);
        assert!(found);
        assert_eq!(rest, ["-p", "subdiff-nn", "--", "x"]);
        let (found, same) = take_flag(&rest, NO_AVX512);
        assert!(!found);
        assert_eq!(same, rest);
    }

    #[test]
    fn a_capped_build_never_runs_avx512() {
        assert!(!level(true).contains("v4"));
        assert!(cpu_model().contains("cores"));
    }
}
