//! The results a user's compute rests on, under faults: `train`, `eval` and `table` killed with
//! SIGKILL at seeded instants and run again end with files byte for byte those of a run never
//! stopped (checkpoints, loss records and curves; episodes, distances and plots; the table's
//! rows, table.md and its chart); two `table` processes on one folder end as one run would.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{subdiff_with_env, text};

/// Instants killed per command.
const KILLS: usize = 20;

/// Held by each test while its processes run: the instants are fractions of a whole run's
/// time, which is only a measure of the runs after it if no other test's processes come or go
/// meanwhile (with four tests on two cores, a run took twice as long beside three others as
/// beside one, and the later instants fell past its end).
static ALONE: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// This test's turn to run alone (a failed test's turn passes on).
fn alone() -> std::sync::MutexGuard<'static, ()> {
    ALONE
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Every file under `dir` by its path below it, with its bytes.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(root, &path, out);
            } else {
                let bytes = std::fs::read(&path).unwrap();
                out.insert(path.strip_prefix(root).unwrap().to_path_buf(), bytes);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The `i`-th of `KILLS` instants, spread over (2%, 90%) of `whole` by the golden ratio's
/// sequence (so the instants differ from one another and from run to run of the test not at all).
fn instant(i: usize, whole: Duration) -> Duration {
    let fraction = (0.5 + i as f64 * 0.618_033_988_749_895).fract();
    whole.mul_f64(0.02 + 0.88 * fraction)
}

/// The quick episodes the commands here run: three rope pairs, 4 control steps, one thread.
const QUICK: [&str; 6] = [
    "--only",
    "circle,s-shape,hairpin",
    "--steps",
    "4",
    "--threads",
    "1",
];

/// subdiff with `args`, run from the repository's root with its episodes in `runs`.
fn subdiff(args: &[&str], runs: &Path) -> Command {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let mut command = Command::new(env!("CARGO_BIN_EXE_subdiff"));
    command
        .args(args)
        .current_dir(root)
        .env("NO_COLOR", "1")
        .env("SUBDIFF_RUNS", runs);
    command
}

/// Runs subdiff with `args` (episodes in `runs`), killed with SIGKILL after `after`; whether
/// it was still running then.
fn killed_after(args: &[&str], runs: &Path, after: Duration) -> bool {
    let mut child = subdiff(args, runs)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("subdiff starts");
    std::thread::sleep(after);
    let running = child.try_wait().unwrap().is_none();
    child.kill().unwrap();
    child.wait().unwrap();
    running
}

/// A file's bytes as they must match between runs: all of them (none is timed).
fn whole(_name: &Path, bytes: Vec<u8>) -> Option<Vec<u8>> {
    Some(bytes)
}

/// Runs `args` (with `out` appended as its output folder) once whole into `dir/whole`, then
/// `KILLS` times killed at an instant and run again to the end into `dir/killed-<i>`; each
/// ends with the same files as the whole run, each compared on what `compared` keeps of it
/// (none: not compared).
fn killed_and_rerun_match_the_whole_run(
    args: &[&str],
    dir: &Path,
    compared: fn(&Path, Vec<u8>) -> Option<Vec<u8>>,
) {
    let with_out = |out: &Path| {
        let mut with_out: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        with_out.extend(["--out".to_string(), out.display().to_string()]);
        (with_out, PathBuf::from(format!("{}-runs", out.display())))
    };
    let run = |out: &Path| {
        let (args, runs) = with_out(out);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let began = Instant::now();
        let output = subdiff_with_env(&args, dir, &[("SUBDIFF_RUNS", &runs)]);
        assert!(output.status.success(), "{}", text(&output));
        began.elapsed()
    };
    let kept = |out: &Path| -> BTreeMap<PathBuf, Option<Vec<u8>>> {
        files(out)
            .into_iter()
            .map(|(name, bytes)| {
                let bytes = compared(&name, bytes);
                (name, bytes)
            })
            .collect()
    };
    let whole = dir.join("whole");
    let took = run(&whole);
    let expected = kept(&whole);
    assert!(expected.values().any(Option::is_some));
    let mut running = 0;
    for i in 0..KILLS {
        let out = dir.join(format!("killed-{i}"));
        let (args, runs) = with_out(&out);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        running += usize::from(killed_after(&args, &runs, instant(i, took)));
        run(&out);
        let got = kept(&out);
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            expected.keys().collect::<Vec<_>>(),
            "{args:?} killed at instant {i}: other files"
        );
        for (name, bytes) in &expected {
            assert!(
                got[name] == *bytes,
                "{args:?} killed at instant {i}: {} differs",
                name.display()
            );
        }
    }
    // Instants past its end kill nothing: nearly all must find it running.
    assert!(
        running >= KILLS - 2,
        "only {running} of {KILLS} instants found {} running",
        args[0]
    );
    eprintln!(
        "{}: killed at {KILLS} instants ({running} found it running), {KILLS} reruns compared \
         with the whole run, all identical",
        args[0]
    );
}

#[test]
fn train_killed_at_twenty_instants_ends_with_the_checkpoints_of_a_run_never_stopped() {
    let _alone = alone();
    let dir = tempfile::tempdir().unwrap();
    let dataset = dir.path().join("rope.safetensors").display().to_string();
    let collect = [
        "collect",
        "--task",
        "rope",
        "--episodes",
        "12",
        "--steps",
        "20",
        "--out",
        &dataset,
    ];
    let output = subdiff_with_env(&collect, dir.path(), &[]);
    assert!(output.status.success(), "{}", text(&output));
    // The quick config, checkpointed every 25 steps: a kill lands between checkpoints.
    let quick = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/configs/quick.toml"),
    )
    .unwrap();
    let config = dir.path().join("config.toml");
    std::fs::write(
        &config,
        quick.replace("checkpoint_every = 100", "checkpoint_every = 25"),
    )
    .unwrap();
    let config = config.display().to_string();
    let train = [
        "train",
        "--task",
        "rope",
        "--config",
        &config,
        "--dataset",
        &dataset,
    ];
    killed_and_rerun_match_the_whole_run(&train, dir.path(), whole);
}

#[test]
fn table_killed_at_twenty_instants_ends_with_the_rows_and_table_of_a_run_never_stopped() {
    let _alone = alone();
    let dir = tempfile::tempdir().unwrap();
    let table = [
        "table",
        "--tasks",
        "rope",
        "--methods",
        "mppi,straight-line",
    ];
    let table = [&table[..], &["--seeds", "0"], &QUICK].concat();
    killed_and_rerun_match_the_whole_run(&table, dir.path(), whole);
}

/// What of an evaluation's file must match between runs: a JSON file without its wall-clock
/// times (an episode run again plans as it did, in other seconds), the rest whole but the
/// report page, which embeds those times in its script.
fn untimed(name: &Path, bytes: Vec<u8>) -> Option<Vec<u8>> {
    fn drop_times(value: &mut serde_json::Value) {
        match value {
            serde_json::Value::Object(map) => {
                for key in ["seconds", "planning_time", "planning_seconds"] {
                    map.remove(key);
                }
                map.values_mut().for_each(drop_times);
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(drop_times),
            _ => {}
        }
    }
    match name.extension().and_then(|e| e.to_str()) {
        Some("html") => None,
        Some("json") => {
            let mut value: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
            drop_times(&mut value);
            Some(serde_json::to_vec(&value).unwrap())
        }
        _ => Some(bytes),
    }
}

#[test]
fn eval_killed_at_twenty_instants_ends_with_the_episodes_and_plots_of_a_run_never_stopped() {
    let _alone = alone();
    let dir = tempfile::tempdir().unwrap();
    let eval = [
        "eval", "--task", "rope", "--method", "mppi", "--seeds", "0,1",
    ];
    let eval = [&eval[..], &QUICK].concat();
    killed_and_rerun_match_the_whole_run(&eval, dir.path(), untimed);
}

/// Starts `table` with `methods` on the quick rows into `out` (its episodes in `runs`).
fn start_table(methods: &str, out: &Path, runs: &Path) -> std::process::Child {
    let out = out.display().to_string();
    let table = [
        "table",
        "--tasks",
        "rope",
        "--methods",
        methods,
        "--seeds",
        "0",
    ];
    subdiff(&[&table[..], &QUICK, &["--out", &out]].concat(), runs)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("subdiff starts")
}

/// Episodes a table run printed as run (not kept, not skipped for a current row).
fn episodes_run(output: &std::process::Output) -> usize {
    assert!(output.status.success(), "{}", text(output));
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .filter(|l| l.contains("min distance") && !l.ends_with("(kept)"))
        .count()
}

#[test]
fn two_table_processes_on_one_folder_end_as_one_run_with_each_episode_run_once() {
    let _alone = alone();
    let dir = tempfile::tempdir().unwrap();
    let one = start_table(
        "mppi,straight-line",
        &dir.path().join("one"),
        &dir.path().join("one-runs"),
    );
    let one = one.wait_with_output().unwrap();
    assert_eq!(episodes_run(&one), 6);
    let expected = files(&dir.path().join("one"));

    // The same rows at once: each unit is run by whichever takes it first; the other waits,
    // then finds its rows current.
    let (out, runs) = (dir.path().join("same"), dir.path().join("same-runs"));
    let both = [
        start_table("mppi,straight-line", &out, &runs),
        start_table("mppi,straight-line", &out, &runs),
    ];
    let run: usize = both
        .map(|c| episodes_run(&c.wait_with_output().unwrap()))
        .iter()
        .sum();
    assert_eq!(run, 6, "an episode was run twice, or not at all");
    assert_eq!(files(&out), expected, "the same rows at once");

    // Different rows at once: the report that ends last has read both.
    let (out, runs) = (dir.path().join("other"), dir.path().join("other-runs"));
    let both = [
        start_table("mppi", &out, &runs),
        start_table("straight-line", &out, &runs),
    ];
    let run: usize = both
        .map(|c| episodes_run(&c.wait_with_output().unwrap()))
        .iter()
        .sum();
    assert_eq!(run, 6);
    assert_eq!(files(&out), expected, "different rows at once");
}
