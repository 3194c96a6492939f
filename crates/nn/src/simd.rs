//! The SIMD level of the matrix-product kernels: what decides a network's last bits.
//!
//! Every matrix product here and in candle's CPU backend goes through the `gemm` crate, which
//! picks its kernels once, at run time, from the CPU: AVX-512 (`x86-64-v4`) where the CPU has
//! it and this build carries those kernels, else AVX2 with FMA (`x86-64-v3`), else portable
//! scalar code. Each level sums in its own order, so the same seed gives the same bits at any
//! thread count and on any CPU **of one level** (the k blocks that `gemm` would size from the
//! cache are fixed by [`cpu::matmul`](crate::cpu::matmul)), and different last bits on another
//! (docs/reliability.md, "What reproduces").
//!
//! The AVX-512 kernels are left out of a build compiled with `--cfg subdiff_no_avx512` in its
//! rustflags (`cargo xtask test --no-avx512` does so in its own target folder): that build runs
//! the AVX2 kernels on any CPU that has them, which is how a machine with AVX-512 runs the
//! level that machines without it run.
//!
//! ```
//! let level = subdiff_nn::KernelLevel::detect();
//! println!("matrix products on {level}");
//! assert_eq!(level.name().parse::<subdiff_nn::KernelLevel>(), Ok(level));
//! ```

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A SIMD level that `gemm` dispatches its f32 kernels to.
/// Serialised as its [`name`](Self::name).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum KernelLevel {
    /// Portable code (no FMA; also every non-x86 CPU without NEON).
    #[serde(rename = "scalar")]
    Scalar,
    /// ARM's NEON.
    #[serde(rename = "neon")]
    Neon,
    /// x86-64 with AVX2 and FMA (Haswell and Zen onwards).
    #[serde(rename = "x86-64-v3")]
    X86V3,
    /// x86-64 with AVX-512 (Skylake-SP, Ice Lake, Zen 4 onwards).
    #[serde(rename = "x86-64-v4")]
    X86V4,
}

impl KernelLevel {
    /// Every level, lowest first.
    pub const ALL: [KernelLevel; 4] = [Self::Scalar, Self::Neon, Self::X86V3, Self::X86V4];

    /// The level this process's matrix products run on: the CPU's, capped at what the build
    /// carries (the rule `gemm` itself follows).
    pub fn detect() -> Self {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        {
            if Self::avx512_built() && std::arch::is_x86_feature_detected!("avx512f") {
                return Self::X86V4;
            }
            if std::arch::is_x86_feature_detected!("fma") {
                return Self::X86V3;
            }
        }
        #[cfg(target_arch = "aarch64")]
        if std::arch::is_aarch64_feature_detected!("neon") {
            return Self::Neon;
        }
        Self::Scalar
    }

    /// Whether this build carries `gemm`'s AVX-512 kernels (not under `--cfg subdiff_no_avx512`).
    pub fn avx512_built() -> bool {
        cfg!(all(target_arch = "x86_64", not(subdiff_no_avx512)))
    }

    /// Its name, as results record it: `x86-64-v4`, `x86-64-v3`, `neon` or `scalar`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Scalar => "scalar",
            Self::Neon => "neon",
            Self::X86V3 => "x86-64-v3",
            Self::X86V4 => "x86-64-v4",
        }
    }

    /// What the level's kernels use, for people.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Scalar => "portable scalar code",
            Self::Neon => "NEON",
            Self::X86V3 => "AVX2 and FMA",
            Self::X86V4 => "AVX-512",
        }
    }
}

impl fmt::Display for KernelLevel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.name(), self.describe())
    }
}

impl FromStr for KernelLevel {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|level| level.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|l| l.name()).collect();
                format!("`{s}` is not a kernel level ({})", names.join(", "))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_read_back_and_unknown_names_are_refused() {
        for level in KernelLevel::ALL {
            assert_eq!(level.name().parse::<KernelLevel>(), Ok(level));
        }
        let err = "avx512".parse::<KernelLevel>().unwrap_err();
        assert!(err.contains("x86-64-v4"), "{err}");
    }

    #[test]
    fn the_detected_level_is_one_this_build_can_run() {
        let level = KernelLevel::detect();
        if !KernelLevel::avx512_built() {
            assert_ne!(level, KernelLevel::X86V4);
        }
        #[cfg(target_arch = "x86_64")]
        assert_ne!(level, KernelLevel::Neon);
    }
}
