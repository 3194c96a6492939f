//! The kernel levels the workspace builds for (crates/nn/src/simd.rs): by default x86-64-v3 on
//! every x86-64 CPU with AVX2 and FMA, AVX-512 CPUs included; with `--kernels x86-64-v4` (or
//! `SUBDIFF_KERNELS=x86-64-v4`) gemm's AVX-512 kernels too (the feature `avx512` of
//! subdiff-nn), which run on CPUs with AVX-512. That build goes to its own target folder, so
//! that switching levels rebuilds nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};

use anyhow::{Context, Result, bail};

/// The option that picks the level, in `subdiff`'s commands, `test` and `bench`.
pub const FLAG: &str = "--kernels";

/// The environment variable that picks it where the option is not given.
pub const ENV: &str = "SUBDIFF_KERNELS";

/// The level a build runs at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Build {
    /// The default build: x86-64-v3 on every x86-64 CPU with AVX2 and FMA.
    Default,
    /// With gemm's AVX-512 kernels: x86-64-v4 on CPUs with AVX-512.
    Avx512,
}

impl Build {
    /// The build `level` names: `x86-64-v4` the AVX-512 one, any other level the default.
    fn named(level: &str) -> Result<Self> {
        match level {
            "x86-64-v4" => Ok(Self::Avx512),
            "x86-64-v3" | "neon" | "scalar" => Ok(Self::Default),
            other => bail!(
                "`{other}` is not a kernel level (x86-64-v3, the default, or x86-64-v4; \
                 neon and scalar are the levels of other CPUs)"
            ),
        }
    }

    /// The build the command's arguments ask for (`--kernels L` or `--kernels=L`), else
    /// `SUBDIFF_KERNELS`, else the default.
    pub fn asked(args: &[String]) -> Result<Self> {
        match flag_value(args)? {
            Some(level) => Self::named(&level),
            None => match std::env::var(ENV) {
                Ok(level) => Self::named(&level).with_context(|| format!("{ENV}={level}")),
                Err(_) => Ok(Self::Default),
            },
        }
    }

    /// Its target folder.
    pub fn target(self, root: &Path) -> PathBuf {
        let target =
            std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
        match self {
            Self::Default => target,
            Self::Avx512 => target.join("x86-64-v4"),
        }
    }

    /// The level it runs on this CPU, for people.
    pub fn level(self) -> &'static str {
        #[cfg(target_arch = "x86_64")]
        {
            if self == Self::Avx512 && cpu_has_avx512() {
                return "x86-64-v4 (AVX-512)";
            }
            if std::arch::is_x86_feature_detected!("fma") {
                return "x86-64-v3 (AVX2 and FMA)";
            }
        }
        "scalar"
    }

    /// Runs `cargo <fixed> <extra>` as this build, in its target folder: criterion's results
    /// land beside the build (criterion reads CARGO_TARGET_DIR too).
    pub fn cargo(self, root: &Path, fixed: &[&str], extra: &[String]) -> Result<ExitStatus> {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut command = Command::new(&cargo);
        command.args(fixed);
        if self == Self::Avx512 {
            command.args(["--features", "subdiff-nn/avx512"]);
            // Its binaries sit one folder deeper than the default build's: one more rpath.
            command.args([
                "--config",
                r#"target.x86_64-unknown-linux-gnu.rustflags=["-C", "link-arg=-Wl,-rpath,$ORIGIN/../../../../.mujoco/lib"]"#,
            ]);
        }
        command
            .args(extra)
            .env("CARGO_TARGET_DIR", self.target(root))
            .current_dir(root)
            .status()
            .with_context(|| format!("cannot run {cargo}"))
    }
}

/// The value of `--kernels` among `args`, if given.
fn flag_value(args: &[String]) -> Result<Option<String>> {
    let mut found = None;
    let mut rest = args.iter();
    while let Some(arg) = rest.next() {
        if arg == "--" {
            break;
        }
        if arg == FLAG {
            let value = rest
                .next()
                .with_context(|| format!("{FLAG} needs a level"))?;
            found = Some(value.clone());
        } else if let Some(value) = arg.strip_prefix(FLAG).and_then(|v| v.strip_prefix('=')) {
            found = Some(value.to_string());
        }
    }
    Ok(found)
}

/// `args` without `--kernels L` (for cargo, which has no such option).
pub fn without_flag(args: &[String]) -> Vec<String> {
    let mut kept = Vec::with_capacity(args.len());
    let mut rest = args.iter();
    while let Some(arg) = rest.next() {
        if arg == "--" {
            kept.push(arg.clone());
            kept.extend(rest.by_ref().cloned());
            break;
        }
        if arg == FLAG {
            rest.next();
        } else if !arg.starts_with(&format!("{FLAG}=")) {
            kept.push(arg.clone());
        }
    }
    kept
}

/// Whether this CPU has AVX-512: then an AVX-512 build runs other kernels than the default.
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

/// On a CPU with AVX-512: the kernel probe (crates/diffusion/examples/kernel_probe.rs) of the
/// default build saved, then the AVX-512 build's compared with it, within a tolerance.
pub fn check_avx512(root: &Path) -> Result<ExitStatus> {
    let saved = Build::Default
        .target(root)
        .join("kernel-check")
        .join("x86-64-v3");
    let probe = |build: Build, mode: &str| {
        let fixed = [
            "run",
            "--quiet",
            "--package",
            "subdiff-diffusion",
            "--example",
            "kernel_probe",
        ];
        let args = [
            "--".to_string(),
            mode.to_string(),
            saved.display().to_string(),
        ];
        build.cargo(root, &fixed, &args)
    };
    let status = probe(Build::Default, "save")?;
    if !status.success() {
        return Ok(status);
    }
    probe(Build::Avx512, "compare")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(args: &[&str]) -> Vec<String> {
        args.iter().map(|a| a.to_string()).collect()
    }

    #[test]
    fn the_flag_names_the_build_and_is_taken_out_for_cargo() {
        let args = strings(&["-p", "subdiff-nn", FLAG, "x86-64-v4", "--", "x", FLAG]);
        assert_eq!(Build::asked(&args).unwrap(), Build::Avx512);
        assert_eq!(
            without_flag(&args),
            strings(&["-p", "subdiff-nn", "--", "x", FLAG])
        );
        let args = strings(&["--kernels=x86-64-v3", "--quiet"]);
        assert_eq!(Build::asked(&args).unwrap(), Build::Default);
        assert_eq!(without_flag(&args), strings(&["--quiet"]));
        assert!(Build::asked(&strings(&[FLAG, "avx512"])).is_err());
        assert!(Build::asked(&strings(&[FLAG])).is_err());
    }

    #[test]
    fn the_avx512_build_has_its_own_target_and_the_default_never_runs_v4() {
        let root = Path::new("/w");
        assert_ne!(Build::Default.target(root), Build::Avx512.target(root));
        assert!(!Build::Default.level().contains("v4"));
        assert_eq!(Build::Avx512.level().contains("v4"), cpu_has_avx512());
        assert!(cpu_model().contains("cores"));
    }
}
