//! The Slurm scripts of the table (scripts/slurm/), run with stand-ins for `sbatch` and
//! `cargo` that record their arguments: the array job over the shards, the merge after it,
//! and each task's shard.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A folder holding an executable `name` that appends its arguments (one call a line) to
/// `calls.log` beside it and prints `output`'s line for its call (or nothing).
fn recorder(name: &str, outputs: &[&str]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("subdiff-slurm-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("calls.log");
    let replies: String = outputs
        .iter()
        .enumerate()
        .map(|(i, o)| format!("  {}) echo '{o}' ;;\n", i + 1))
        .collect();
    let script = format!(
        "#!/bin/bash\necho \"$*\" >> '{}'\nn=$(wc -l < '{}')\ncase $n in\n{replies}esac\n",
        log.display(),
        log.display()
    );
    let path = dir.join(name);
    std::fs::write(&path, script).unwrap();
    Command::new("chmod").arg("+x").arg(&path).status().unwrap();
    dir
}

fn with_path(dir: &Path) -> String {
    format!(
        "{}:{}",
        dir.display(),
        std::env::var("PATH").unwrap_or_default()
    )
}

#[test]
fn submit_runs_the_shards_as_an_array_then_the_merge_after_them() {
    let fake = recorder("sbatch", &["4242;cluster", "4243"]);
    let run = Command::new("bash")
        .args(["scripts/slurm/submit.sh", "3", "--sets", "50"])
        .current_dir(root())
        .env("PATH", with_path(&fake))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let calls = std::fs::read_to_string(fake.join("calls.log")).unwrap();
    let calls: Vec<&str> = calls.lines().collect();
    assert_eq!(calls.len(), 2, "{calls:?}");
    assert!(
        calls[0].contains("--array=0-2")
            && calls[0].contains("SHARDS=3")
            && calls[0].ends_with("scripts/slurm/table.sbatch --sets 50"),
        "{}",
        calls[0]
    );
    assert!(
        calls[1].contains("--dependency=afterok:4242 ")
            && calls[1].ends_with("scripts/slurm/table-merge.sbatch --sets 50"),
        "{}",
        calls[1]
    );
    assert!(stdout.contains("merge: job 4243"), "{stdout}");
    std::fs::remove_dir_all(fake).unwrap();
}

#[test]
fn each_array_task_runs_its_shard_and_the_merge_rebuilds_the_table() {
    let fake = recorder("cargo", &[]);
    let script = |name: &str, env: &[(&str, &str)]| {
        let run = Command::new("bash")
            .arg(root().join("scripts/slurm").join(name))
            .args(["--seeds", "0"])
            .current_dir(std::env::temp_dir())
            .env("PATH", with_path(&fake))
            .env("SLURM_SUBMIT_DIR", root())
            .envs(env.iter().copied())
            .output()
            .unwrap();
        (
            run.status.success(),
            String::from_utf8_lossy(&run.stderr).into_owned(),
        )
    };
    let shard = [
        ("SHARDS", "3"),
        ("SLURM_ARRAY_TASK_ID", "1"),
        ("SLURM_CPUS_PER_TASK", "2"),
    ];
    for (name, env) in [("table.sbatch", &shard[..]), ("table-merge.sbatch", &[])] {
        let (ok, message) = script(name, env);
        assert!(ok, "{name}: {message}");
    }
    // Not an array task: refused, naming what is missing, and nothing run.
    let (ok, message) = script("table.sbatch", &shard[..1]);
    assert!(!ok && message.contains("SLURM_ARRAY_TASK_ID"), "{message}");
    let calls = std::fs::read_to_string(fake.join("calls.log")).unwrap();
    assert_eq!(
        calls.lines().collect::<Vec<_>>(),
        [
            "xtask table --shard 1/3 --threads 2 --seeds 0",
            "xtask table --report-only --seeds 0"
        ]
    );
    std::fs::remove_dir_all(fake).unwrap();
}
