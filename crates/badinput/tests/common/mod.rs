//! What the loaders' suites share: the repository's files, and a small real dataset.

#![allow(dead_code)] // each suite uses its part

use std::path::{Path, PathBuf};

/// Cases per loader.
pub const CASES: usize = 2000;

/// `assets/<relative>`.
pub fn asset(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets")
        .join(relative)
}

/// Files of other kinds, for the wrong-kind cases: a config, a test set, an MJCF model, a
/// checkpoint's TOML, and a few bytes of a PNG.
pub fn other_kinds() -> Vec<Vec<u8>> {
    let mut others: Vec<Vec<u8>> = [
        "configs/quick.toml",
        "testsets/rope.toml",
        "models/rope.xml",
        "checkpoints/rope/reachability/checkpoint.toml",
    ]
    .iter()
    .map(|f| std::fs::read(asset(f)).unwrap())
    .collect();
    others.push(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec());
    others
}

/// Prints the tally of a suite in one write, a line per kind (`tally | loader | kind | cases |
/// accepted | refused`), for docs/reliability.md.
pub fn report(loader: &str, tally: &subdiff_badinput::Tally) {
    let lines: String = tally
        .by_kind
        .iter()
        .map(|(kind, (cases, accepted, refused))| {
            format!("tally | {loader} | {kind:?} | {cases} | {accepted} | {refused}\n")
        })
        .collect();
    print!("{loader}: {} cases\n{lines}", tally.total());
}

/// A small real rope dataset (3 random-policy trajectories of 6 steps) at `path`.
pub fn small_dataset(path: &Path) -> subdiff_dataset::Dataset {
    use subdiff_tasks::{CollectPlan, RandomPolicyConfig, RopeTask, collect};
    let task = RopeTask::new().unwrap();
    let config = RandomPolicyConfig {
        steps: 6,
        ..RandomPolicyConfig::default()
    };
    let plan = CollectPlan {
        episodes: 3,
        seed: 1,
        shard: (0, 1),
        chunk_size: 3,
    };
    collect(&task, &config, &plan, path, &|_| {}).unwrap()
}
