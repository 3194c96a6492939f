//! The `--kernels` option of the commands that train or run networks.

use anyhow::Result;
use subdiff_nn::KernelLevel;

/// `--kernels LEVEL` (or `SUBDIFF_KERNELS`): the kernel level the command must run at.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct Kernels {
    /// The kernel level of the network's matrix products, checked before anything runs
    /// (default: this build's on this CPU, x86-64-v3 on every x86-64 CPU with AVX2 and FMA).
    /// x86-64-v4 (AVX-512: faster, other last bits) needs a build with the feature `avx512`
    /// and a CPU with AVX-512: `cargo xtask <command> --kernels x86-64-v4` builds and runs one.
    #[arg(long, env = "SUBDIFF_KERNELS", value_name = "LEVEL")]
    kernels: Option<KernelLevel>,
}

impl Kernels {
    /// The level this run is at: the one asked for, if this process runs it, else the error.
    pub fn check(self) -> Result<KernelLevel> {
        check(self.kernels)
    }
}

/// The level a run asked for `asked` is at: this process's, if it is the one asked for.
pub fn check(asked: Option<KernelLevel>) -> Result<KernelLevel> {
    if let Some(level) = asked {
        level.check_runs_here().map_err(|why| {
            anyhow::anyhow!(
                "--kernels {}: {why} (`cargo xtask <command> --kernels {}` builds and runs a \
                 subdiff that does)",
                level.name(),
                level.name()
            )
        })?;
    }
    Ok(KernelLevel::detect())
}
