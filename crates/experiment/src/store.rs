//! The episode store: each finished episode is kept with a key over everything that decides
//! it, so that a rerun into the same folder reuses exactly the episodes that would come out the
//! same and recomputes the others (what `eval` and `table` rest on).
//!
//! The key is the SHA-256 of: the results format, the method and the version of its behaviour
//! ([`Method::behaviour`]), the full planner config, the
//! content hash of each checkpoint the method loads, the task model's fingerprint, the pair
//! (scripts and goal), the seed, the episode length and the SIMD level of the matrix products
//! ([`KernelLevel`]). The thread count is not in it: an episode is the same bits at any thread
//! count, on one level. Every episode kept before the level entered the key was made at
//! `x86-64-v4` (the Xeon of docs/results.md), so that level alone is left out of the key's
//! text: those episodes keep their keys, and a machine at another level runs its own. So is
//! behaviour version 1, that of every episode kept before versions (Table 1's rows, checked
//! by re-running one episode of each row: docs/reliability.md, "What reproduces"). A method
//! that runs no network is keyed at `x86-64-v4` on `x86-64-v3` too ([`keyed_level`]): no
//! matrix product decides its episodes, and the two levels make the same bits.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use subdiff_nn::KernelLevel;
use subdiff_planner::{Method, PlannerConfig};
use subdiff_tasks::{EpisodeRecord, Task, TestPair};

/// The results format: bump it when what an episode records, or how it runs, changes.
pub const RESULTS_FORMAT: u32 = 1;

/// What decides every episode of one evaluation.
#[derive(Serialize)]
struct Common {
    format: u32,
    method: String,
    #[serde(skip_serializing_if = "is_first_behaviour")]
    behaviour: u32,
    config: PlannerConfig,
    /// Checkpoint content hashes by folder name (`diffuser`, `reachability`).
    models: BTreeMap<String, String>,
    model: String,
    #[serde(skip_serializing_if = "keyed_before_levels")]
    kernels: KernelLevel,
}

/// Whether `version` is the behaviour of every episode kept before versions entered the key.
fn is_first_behaviour(version: &u32) -> bool {
    *version == first_behaviour()
}

/// Whether `level` is the one every episode kept before levels entered the key was made at.
fn keyed_before_levels(level: &KernelLevel) -> bool {
    *level == level_before_levels()
}

/// One kept episode's file: its key, the kernel level and the behaviour version that made it
/// (both also in the key; files kept before they were recorded were made at `x86-64-v4`, by
/// version 1), then its record (owned when read, borrowed when written).
#[derive(Serialize, Deserialize)]
struct Kept<R> {
    key: String,
    #[serde(default = "level_before_levels")]
    kernels: KernelLevel,
    #[serde(default = "first_behaviour")]
    behaviour: u32,
    record: R,
}

/// The behaviour version of every episode kept before versions were recorded.
fn first_behaviour() -> u32 {
    1
}

/// The level every episode kept before levels were recorded was made at.
fn level_before_levels() -> KernelLevel {
    KernelLevel::X86V4
}

/// The kernel level that `method`'s episodes on `level` are keyed at. A method that loads no
/// checkpoint (MPPI alone, the oracle) runs no network, so no `gemm` product decides its
/// episodes, and `x86-64-v3` makes the bits `x86-64-v4` does: one MuJoCo build, the same
/// portable Rust, and glibc's FMA variants of libm at both. Its `x86-64-v3` episodes take the
/// keys of `x86-64-v4`, so that rows made on either level are one table's
/// (`crates/cli/tests/behaviour.rs` holds the two levels' digests to each other). Other levels
/// keep their own: without FMA, libm may round otherwise.
pub fn keyed_level(method: Method, level: KernelLevel) -> KernelLevel {
    match level {
        KernelLevel::X86V3 if method.folders().is_empty() => KernelLevel::X86V4,
        level => level,
    }
}

/// Where one episode is kept.
pub struct Slot {
    stem: String,
    key: String,
    /// The record kept under this slot's key, if any.
    pub kept: Option<EpisodeRecord>,
}

/// A file written beside each kept episode, before it (so that an episode is kept only with
/// it): its extension, and its writer given the path and the record.
type Attachment = (
    &'static str,
    Box<dyn Fn(&Path, &EpisodeRecord) -> Result<()>>,
);

/// The kept episodes of an evaluation folder.
pub struct Store {
    dir: PathBuf,
    common: Common,
    /// The level the store reads as: this machine's, or another's ([`Store::at_level`]).
    level: KernelLevel,
    method: Method,
    attachment: Option<Attachment>,
}

impl Store {
    /// The episodes of `method` with `config` and the models in `models_dir`, on `task`,
    /// kept in `dir` (created if missing).
    pub fn new(
        dir: &Path,
        task: &dyn Task,
        method: Method,
        config: &PlannerConfig,
        models_dir: &Path,
    ) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let mut models = BTreeMap::new();
        for folder in method.folders() {
            let hash = subdiff_nn::checkpoint::content_hash(&models_dir.join(folder))?;
            models.insert(folder.to_string(), hash);
        }
        let level = KernelLevel::detect();
        Ok(Self {
            dir: dir.to_path_buf(),
            common: Common {
                format: RESULTS_FORMAT,
                method: method.name().to_string(),
                behaviour: method.behaviour(),
                config: config.clone(),
                models,
                model: task.model().fingerprint(),
                kernels: keyed_level(method, level),
            },
            level,
            method,
            attachment: None,
        })
    }

    /// The same store, with keys as if made on `level`: what a report of rows made on another
    /// machine reads. Such a store keeps nothing ([`keep`](Self::keep) refuses).
    pub fn at_level(mut self, level: KernelLevel) -> Self {
        self.level = level;
        self.common.kernels = keyed_level(self.method, level);
        self
    }

    /// The same store, writing `<stem>.<extension>` with `write` beside each episode it keeps
    /// (a plot, say), before the episode itself.
    pub fn with_attachment(
        mut self,
        extension: &'static str,
        write: impl Fn(&Path, &EpisodeRecord) -> Result<()> + 'static,
    ) -> Self {
        self.attachment = Some((extension, Box::new(write)));
        self
    }

    /// The key of the episode of `pair` at `seed` (added to the pair's own), `steps` long: all
    /// that decides it, hashed (no file is read).
    pub fn key(&self, pair: &TestPair, seed: u64, steps: usize) -> String {
        #[derive(Serialize)]
        struct Episode<'a> {
            common: &'a Common,
            pair: &'a TestPair,
            seed: u64,
            steps: usize,
        }
        let episode = Episode {
            common: &self.common,
            pair,
            seed,
            steps,
        };
        let json = serde_json::to_vec(&episode).expect("keys serialise");
        format!("{:x}", Sha256::digest(json))
    }

    /// The slot of the episode of `pair` at `seed`, `steps` long: its file name, its
    /// [`key`](Self::key), and its record if one is kept under that key.
    pub fn slot(&self, pair: &TestPair, seed: u64, steps: usize) -> Slot {
        let key = self.key(pair, seed, steps);
        let stem = format!("{}-seed{}-steps{steps}", pair.name, pair.episode_seed(seed));
        let kept = std::fs::read(self.path(&stem, "json"))
            .ok()
            .and_then(|bytes| serde_json::from_slice::<Kept<EpisodeRecord>>(&bytes).ok())
            .and_then(|kept| (kept.key == key).then_some(kept.record));
        Slot { stem, key, kept }
    }

    /// Keeps `record` in `slot` (atomically), after its attachment.
    pub fn keep(&self, slot: &Slot, record: &EpisodeRecord) -> Result<()> {
        let here = KernelLevel::detect();
        anyhow::ensure!(
            self.level == here,
            "{}: an episode made on {here} cannot be kept with the keys of {}",
            self.dir.display(),
            self.level
        );
        if let Some((extension, write)) = &self.attachment {
            write(&self.path(&slot.stem, extension), record)?;
        }
        let kept = Kept {
            key: slot.key.clone(),
            kernels: self.level,
            behaviour: self.common.behaviour,
            record,
        };
        let path = self.path(&slot.stem, "json");
        subdiff_files::write(&path, &serde_json::to_vec(&kept)?)
            .with_context(|| format!("writing {}", path.display()))
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, stem: &str, extension: &str) -> PathBuf {
        self.dir.join(format!("{stem}.{extension}"))
    }
}

/// Every episode kept in `dir`, by file name (without `.json`), in name order, whatever its
/// key: what a reader of past runs wants, not what a rerun may reuse.
pub fn read_folder(dir: &Path) -> Result<Vec<(String, EpisodeRecord)>> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("reading kept episodes in {}", dir.display()))?;
    let mut episodes = Vec::new();
    for entry in entries {
        let path = entry?.path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
        let kept: Kept<EpisodeRecord> = serde_json::from_slice(&bytes)
            .with_context(|| format!("{}: not a kept episode", path.display()))?;
        let stem = path
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        episodes.push((stem, kept.record));
    }
    episodes.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(episodes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn common(kernels: KernelLevel) -> String {
        versioned(kernels, 1)
    }

    fn versioned(kernels: KernelLevel, behaviour: u32) -> String {
        let common = Common {
            format: RESULTS_FORMAT,
            method: "mppi".into(),
            behaviour,
            config: PlannerConfig::default(),
            models: BTreeMap::new(),
            model: "fingerprint".into(),
            kernels,
        };
        serde_json::to_string(&common).unwrap()
    }

    #[test]
    fn a_new_behaviour_version_is_a_new_key_and_version_1_keeps_the_old_ones() {
        let first = versioned(KernelLevel::X86V4, 1);
        assert!(!first.contains("behaviour"), "{first}");
        let second = versioned(KernelLevel::X86V4, 2);
        assert!(second.contains(r#""behaviour":2"#), "{second}");

        // A kept file from before versions were recorded reads as made by version 1.
        let old: Kept<u32> = serde_json::from_str(r#"{"key":"ab","record":7}"#).unwrap();
        assert_eq!((old.behaviour, old.record), (1, 7));
    }

    #[test]
    fn an_option_left_at_its_default_is_not_in_the_key() {
        // An option added with a `None` default must not change the key of every episode
        // kept before it (`generator.threshold` once did, as `null`).
        let config = serde_json::to_string(&PlannerConfig::default()).unwrap();
        assert!(!config.contains("null"), "{config}");
    }

    #[test]
    fn the_level_is_in_the_key_but_at_the_level_of_every_older_key() {
        // At x86-64-v4 the key's text is what it was before levels: older keys still match.
        let v4 = common(KernelLevel::X86V4);
        assert!(!v4.contains("kernels"), "{v4}");
        assert!(v4.ends_with(r#""model":"fingerprint"}"#), "{v4}");
        let v3 = common(KernelLevel::X86V3);
        assert!(v3.contains(r#""kernels":"x86-64-v3""#), "{v3}");
        assert_ne!(common(KernelLevel::Scalar), v3);

        // A kept file from before levels were recorded reads as made at x86-64-v4.
        let old: Kept<u32> = serde_json::from_str(r#"{"key":"ab","record":7}"#).unwrap();
        assert_eq!((old.kernels, old.record), (KernelLevel::X86V4, 7));
    }

    #[test]
    fn a_method_without_networks_shares_the_keys_of_v3_and_v4_and_no_other() {
        use KernelLevel::{Neon, Scalar, X86V3, X86V4};
        for method in [Method::Mppi, Method::Oracle] {
            assert_eq!(keyed_level(method, X86V3), X86V4, "{}", method.name());
            assert_eq!(keyed_level(method, X86V4), X86V4);
            assert_eq!(keyed_level(method, Scalar), Scalar);
            assert_eq!(keyed_level(method, Neon), Neon);
        }
        for method in Method::ALL.into_iter().filter(|m| !m.folders().is_empty()) {
            for level in KernelLevel::ALL {
                assert_eq!(keyed_level(method, level), level, "{}", method.name());
            }
        }
    }
}
