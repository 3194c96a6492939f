//! The SIMD level of the matrix-product kernels: what decides a network's last bits.
//!
//! Every matrix product here and in candle's CPU backend goes through the `gemm` crate, which
//! picks its kernels once, at run time, among those the build carries: AVX-512 (`x86-64-v4`)
//! where the CPU has it and the build carries those kernels, else AVX2 with FMA (`x86-64-v3`),
//! else portable scalar code. Each level sums in its own order, so the same seed gives the same
//! bits at any thread count and on any CPU **of one level** (the k blocks that `gemm` would
//! size from the cache are fixed by [`cpu::matmul`](crate::cpu::matmul)), and different last
//! bits on another (docs/reliability.md, "What reproduces").
//!
//! **`x86-64-v3` is the level of every x86-64 CPU with AVX2 and FMA**, AVX-512 CPUs included:
//! a default build leaves `gemm`'s AVX-512 kernels out, so that a row made on one x86-64 machine
//! reruns to the same bits on any other. The AVX-512 kernels are an opt-in for speed, the
//! feature `avx512` of this crate (`subdiff-nn = { features = ["avx512"] }` in a user's
//! manifest; `--kernels x86-64-v4` or `SUBDIFF_KERNELS=x86-64-v4` for `cargo xtask`'s commands):
//! a build with it runs `x86-64-v4` on CPUs with AVX-512 and `x86-64-v3` on the others. CPUs
//! without FMA run `scalar`, ARM CPUs `neon`: levels of their own.
//!
//! ```
//! let level = subdiff_nn::KernelLevel::detect();
//! println!("matrix products on {level}");
//! assert_eq!(level.name().parse::<subdiff_nn::KernelLevel>(), Ok(level));
//! #[cfg(all(target_arch = "x86_64", not(feature = "avx512")))]
//! assert_ne!(level, subdiff_nn::KernelLevel::X86V4);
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

    /// Whether this build carries `gemm`'s AVX-512 kernels (the feature `avx512`).
    pub fn avx512_built() -> bool {
        cfg!(all(target_arch = "x86_64", feature = "avx512"))
    }

    /// Whether this process's matrix products run on this level; if not, why not and what
    /// would run it.
    pub fn check_runs_here(self) -> Result<(), String> {
        let here = Self::detect();
        if self == here {
            return Ok(());
        }
        Err(match (self, here) {
            (Self::X86V4, _) if !Self::avx512_built() => format!(
                "{} needs gemm's AVX-512 kernels, which this build leaves out (they come with \
                 the feature `avx512` of subdiff-nn); it runs {here}",
                self.name()
            ),
            (Self::X86V4, _) => format!(
                "{} needs a CPU with AVX-512; this one runs {here}",
                self.name()
            ),
            (Self::X86V3, Self::X86V4) => format!(
                "this build carries gemm's AVX-512 kernels (the feature `avx512`) and so runs \
                 {here} on this CPU; {} is a default build's",
                self.name()
            ),
            _ => format!("this build runs {here} on this CPU, not {}", self.name()),
        })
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

    #[test]
    fn only_the_detected_level_runs_here_and_the_others_say_why() {
        let here = KernelLevel::detect();
        assert_eq!(here.check_runs_here(), Ok(()));
        for level in KernelLevel::ALL.into_iter().filter(|l| *l != here) {
            let why = level.check_runs_here().unwrap_err();
            assert!(why.contains(here.name()), "{level}: {why}");
            if level == KernelLevel::X86V4 && !KernelLevel::avx512_built() {
                assert!(why.contains("`avx512`"), "{why}");
            }
        }
    }
}
