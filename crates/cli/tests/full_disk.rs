//! A full disk: `collect`, `train` and `table` writing onto a filesystem with no space left
//! each stop with one error that names the file and the problem, and leave the dataset, the
//! checkpoint and the rows written before exactly as they were, with no temporary behind.
//!
//! The disk is a 16 MiB tmpfs mounted in a mount namespace of the test's own (`unshare`), so
//! that no privilege outside it is needed; the test re-runs this binary in there.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{subdiff_with_env, text};

/// Where the inner test finds the small disk (set only inside the namespace).
const DISK: &str = "SUBDIFF_TEST_SMALL_DISK";

#[test]
fn a_full_disk_keeps_the_dataset_checkpoint_and_rows_and_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let disk = dir.path().join("disk");
    std::fs::create_dir(&disk).unwrap();
    let this = std::env::current_exe().unwrap();
    let output = Command::new("unshare")
        .args(["--map-root-user", "--mount", "sh", "-c"])
        .arg(r#"mount -t tmpfs -o size=16m tmpfs "$0" && exec "$1" --exact "$2" --ignored --nocapture"#)
        .arg(&disk)
        .arg(&this)
        .arg("on_a_small_disk_that_fills")
        .env(DISK, &disk)
        .output()
        .expect("unshare (util-linux) runs");
    let shown = text(&output);
    assert!(
        output.status.success() && shown.contains("1 passed"),
        "the test on a small disk (a tmpfs in a mount namespace of its own):\n{shown}"
    );
}

/// The bytes of every file under `dir`, by path (sorted).
fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(folder) = pending.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                pending.push(path);
            } else {
                let bytes = std::fs::read(&path).unwrap();
                out.push((path, bytes));
            }
        }
    }
    out.sort();
    out
}

/// Runs subdiff (its outputs on `disk`) and checks that it ran out of space: one error line,
/// naming a file on `disk` and the problem, exit code 1, no panic.
fn runs_out_of_space(line: &str, disk: &Path) {
    let args: Vec<&str> = line.split(' ').collect();
    let output = subdiff_with_env(&args, disk, &[("SUBDIFF_RUNS", &disk.join("runs"))]);
    let shown = text(&output);
    assert_eq!(output.status.code(), Some(1), "{args:?}:\n{shown}");
    let errors: Vec<&str> = shown.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{args:?}:\n{shown}");
    assert!(
        errors[0].contains(&disk.display().to_string())
            && errors[0].contains("No space left on device"),
        "{args:?}: {}",
        errors[0]
    );
    assert!(!shown.contains("panicked"), "{args:?}:\n{shown}");
    eprintln!("{}: {}", args[0], errors[0]);
}

#[test]
#[ignore = "run by a_full_disk_keeps_the_dataset_checkpoint_and_rows_and_names_the_file, on its small disk"]
fn on_a_small_disk_that_fills() {
    let disk = PathBuf::from(std::env::var_os(DISK).expect("the small disk's path"));
    let runs = disk.join("runs");
    let env = [("SUBDIFF_RUNS", runs.as_path())];
    let succeeds = |line: &str| {
        let args: Vec<&str> = line.split(' ').collect();
        let output = subdiff_with_env(&args, &disk, &env);
        assert!(output.status.success(), "{args:?}:\n{}", text(&output));
    };
    let path = |name: &str| disk.join(name).display().to_string();
    let (dataset, models, table) = (path("rope.safetensors"), path("models"), path("table"));
    let quick = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/configs/quick.toml"),
    )
    .unwrap();
    let (config, longer) = (path("quick.toml"), path("longer.toml"));
    std::fs::write(&config, &quick).unwrap();
    std::fs::write(&longer, quick.replace("steps = 300", "steps = 600")).unwrap();

    // Command lines as text (the temporary folder's path holds no space).
    let collect =
        |episodes| format!("collect --task rope --episodes {episodes} --steps 10 --out {dataset}");
    let train =
        |config| format!("train --task rope --config {config} --dataset {dataset} --out {models}");
    let table_run = |only| {
        format!(
            "table --tasks rope --methods mppi --only {only} --seeds 0 --steps 3 --threads 1 --out {table}"
        )
    };

    // What there is before the disk fills.
    succeeds(&collect(4));
    succeeds(&train(&config));
    succeeds(&table_run("circle"));
    let before = files(&disk);

    // Fill it.
    let mut filler = std::fs::File::create(disk.join("filler")).unwrap();
    let block = vec![7u8; 1 << 16];
    while std::io::Write::write_all(&mut filler, &block).is_ok() {}
    drop(filler);

    // A new dataset over the old, a longer training run resumed, a new pair's row.
    runs_out_of_space(&collect(8), &disk);
    runs_out_of_space(&train(&longer), &disk);
    runs_out_of_space(&table_run("circle,s-shape"), &disk);

    // Everything as it was (the filler aside), and no temporary left behind.
    let mut after = files(&disk);
    after.retain(|(path, _)| !path.ends_with("filler"));
    let names =
        |files: &[(PathBuf, Vec<u8>)]| files.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(&after), names(&before), "files added or removed");
    for ((path, was), (_, is)) in before.iter().zip(&after) {
        assert!(was == is, "{} changed", path.display());
    }
}
