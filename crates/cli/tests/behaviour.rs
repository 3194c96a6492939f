//! Each Table 1 row's behaviour, pinned: the quick episode of every row on both tasks
//! (`subdiff table --quick`, every row), digested, against the digest recorded in
//! `tests/behaviour.toml` with the episode's key (all that decides it but the code: the
//! method and its behaviour version, config, models, pair, seed, length, kernel level). An
//! episode whose key is the recorded one but whose digest is not was changed by the code: that
//! fails here until the method's version (`Method::behaviour`) is bumped, so that no kept row
//! stays current once the code that decided it has changed. A new key (new models, a new
//! config, a bumped version) fails too, until today's digests are recorded. A key recorded at
//! several levels (a method without networks is keyed alike at x86-64-v3 and v4) holds
//! today's episode to each of their digests, so one CPU checks the other level's bits too.

mod common;

use std::path::Path;

use common::{subdiff_with_env, text};
use serde::Deserialize;
use sha2::{Digest, Sha256};

/// Every row of the table, the control rows included.
const ROWS: [&str; 10] = [
    "subgoal-diffuser",
    "diffusion-policy",
    "decision-diffuser",
    "mppi",
    "receding-horizon",
    "fixed-horizon",
    "no-coarse-to-fine",
    "no-redistribution",
    "straight-line",
    "oracle",
];

/// What a kept episode's file holds that this test reads.
#[derive(Deserialize)]
struct Kept {
    key: String,
    kernels: String,
    record: Record,
}

/// What an episode did: the distances, the gripper's path and the keypoints' (no timings).
#[derive(Deserialize)]
struct Record {
    distances_cm: Vec<f64>,
    gripper: Vec<[f64; 3]>,
    trajectory: Vec<Vec<f64>>,
}

impl Record {
    /// The SHA-256 of its values' bits.
    fn digest(&self) -> String {
        let mut hash = Sha256::new();
        let values = self
            .distances_cm
            .iter()
            .chain(self.gripper.iter().flatten())
            .chain(self.trajectory.iter().flatten());
        for value in values {
            hash.update(value.to_le_bytes());
        }
        format!("{:x}", hash.finalize())
    }
}

/// The string `f` of one level's record (empty if missing).
fn field<'a>(level: &'a toml::Value, f: &str) -> &'a str {
    level.get(f).and_then(|v| v.as_str()).unwrap_or_default()
}

/// The one episode kept in `dir`.
fn kept_episode(dir: &Path) -> Kept {
    let files: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.extension().is_some_and(|e| e == "json"))
        .collect();
    assert_eq!(files.len(), 1, "{}: {files:?}", dir.display());
    serde_json::from_slice(&std::fs::read(&files[0]).unwrap()).unwrap()
}

#[test]
fn every_rows_quick_episode_is_the_one_recorded_for_its_behaviour_version() {
    let dir = tempfile::tempdir().unwrap();
    let (out, runs) = (dir.path().join("quick"), dir.path().join("runs"));
    let methods = ROWS.join(",");
    let args = [
        "table",
        "--quick",
        "--methods",
        &methods,
        "--out",
        &out.display().to_string(),
    ];
    let run = subdiff_with_env(&args, dir.path(), &[("SUBDIFF_RUNS", &runs)]);
    assert!(run.status.success(), "{}", text(&run));

    let recorded_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/behaviour.toml");
    let recorded: toml::Table = toml::from_str(&std::fs::read_to_string(&recorded_path).unwrap())
        .unwrap_or_else(|e| panic!("{}: {e}", recorded_path.display()));
    let (mut changed, mut unrecorded, mut record) = (Vec::new(), Vec::new(), String::new());
    for task in ["rope", "notebook"] {
        for row in ROWS {
            let episodes = runs.join(format!("table/{task}-authored-{row}/episodes"));
            let kept = kept_episode(&episodes);
            let digest = kept.record.digest();
            let name = format!("{task}.{row}");
            record += &format!(
                "[{name}]\n\"{}\" = {{ key = \"{}\", digest = \"{digest}\" }}\n",
                kept.kernels, kept.key
            );
            let Some(entry) = recorded
                .get(task)
                .and_then(|t| t.get(row))
                .and_then(|e| e.as_table())
            else {
                changed.push(format!("{name}: nothing recorded"));
                continue;
            };
            // Every level recorded under today's key claims today's episode: a method keyed
            // alike on two levels (one without networks, `keyed_level`) must make their bits.
            for (level, at) in entry.iter().filter(|(_, at)| field(at, "key") == kept.key) {
                if field(at, "digest") != digest {
                    changed.push(format!(
                        "{name}: the quick episode changed under the key recorded at {level} \
                         (recorded {}, now {digest} at {}): the code changed what it does; \
                         bump `Method::behaviour` for its method and record the new digests",
                        field(at, "digest"),
                        kept.kernels
                    ));
                }
            }
            match entry.get(&kept.kernels) {
                None => unrecorded.push(name),
                Some(at) if field(at, "key") != kept.key => changed.push(format!(
                    "{name}: a new key (its config, models or behaviour version changed): \
                     record today's digest"
                )),
                Some(_) => {}
            }
        }
    }
    assert!(
        changed.is_empty(),
        "{}\n\nToday's digests, at {}:\n{record}",
        changed.join("\n"),
        recorded_path.display()
    );
    // A kernel level with no digests yet (another CPU's) has nothing to compare with.
    if !unrecorded.is_empty() {
        eprintln!(
            "no digest recorded at this kernel level for {}; today's:\n{record}",
            unrecorded.join(", ")
        );
    }
}
