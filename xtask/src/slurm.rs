//! `cargo xtask slurm-check`: a throwaway single-node Slurm cluster on this machine (munged,
//! slurmctld and slurmd from Debian's packages, their state under `target/slurm-check/`), and
//! the project's Slurm scripts run through it: the quick table and a small collection sharded
//! into array tasks and merged, one task cancelled in the middle of its work and resubmitted,
//! each compared byte for byte with the same work done in one process. Nothing outside this
//! machine is contacted; the daemons are stopped and their state removed on success and on
//! failure alike.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail, ensure};

use crate::apt;

/// The CPUs each array task asks for, and the `--threads` its work runs on: two tasks share a
/// 2-core node without oversubscribing it.
const TASK_CPUS: usize = 1;

/// Runs the check from the workspace `root` (the release `subdiff` already built).
pub fn check(root: &Path) -> Result<()> {
    for (binary, package) in [
        ("sbatch", "slurm-wlm"),
        ("slurmctld", "slurm-wlm"),
        ("munged", "munge"),
    ] {
        if !on_path(binary) {
            apt::install(package)?;
        }
    }
    let cluster = Cluster::start(&root.join("target").join("slurm-check"))?;
    println!("slurm-check: one node, {} CPUs, idle", cluster.cpus);
    cluster.sinfo()?;
    collection(root, &cluster)?;
    let quick = ["--quick".to_string()];
    let single = cluster.dir.join("table-single");
    table_single(root, &cluster, &single, &quick)?;

    let sharded = cluster.dir.join("table-slurm");
    let jobs = cluster.submit_table(root, &sharded, &quick)?;
    cluster.wait(&jobs)?;
    cluster.expect_completed(&jobs)?;
    same_files(&single, &sharded, "table")?;
    println!(
        "slurm-check: the table in 2 array tasks and a merge is the single run's, byte for byte"
    );

    // Episodes long enough that a shard is still at work when the first row appears.
    let longer = [
        "--quick".to_string(),
        "--steps".to_string(),
        "20".to_string(),
    ];
    let single_longer = cluster.dir.join("table-single-20");
    table_single(root, &cluster, &single_longer, &longer)?;
    fault(root, &cluster, &single_longer, &longer)?;
    println!("slurm-check: every job as expected; sacct (job completion records):");
    cluster.sacct()?;
    Ok(())
}

/// Cancels shard 0 in the middle of its work, then resubmits: the merge of the first
/// submission never runs, and the second completes the table as the single run has it.
fn fault(root: &Path, cluster: &Cluster, single: &Path, options: &[String]) -> Result<()> {
    let out = cluster.dir.join("table-fault");
    let jobs = cluster.submit_table(root, &out, options)?;
    // Shard 0 is cancelled once it has finished its first episode (its log says so) and
    // before it has finished the rest.
    let victim = format!("{}_0", jobs.array);
    let started = Instant::now();
    while !cluster.log(&victim).contains("min distance") {
        ensure!(
            started.elapsed() < Duration::from_secs(600),
            "shard 0 finished no episode in 10 minutes:\n{}",
            cluster.log(&victim)
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    run(cluster.command("scancel").arg(&victim))?;
    cluster.wait(&jobs)?;
    let states = cluster.states()?;
    ensure!(
        states.get(&victim).map(String::as_str) == Some("CANCELLED"),
        "array task {victim} was to be cancelled in the middle of its work: {states:?}"
    );
    ensure!(
        states.get(&jobs.merge).is_none_or(|s| s != "COMPLETED"),
        "the merge {} ran although a shard was cancelled",
        jobs.merge
    );
    let left = rows(&out)?.len();
    let all = rows(single)?.len();
    ensure!(
        left < all,
        "the cancelled submission left {left} of {all} rows"
    );
    let done = cluster.log(&victim).matches("min distance").count();
    println!(
        "slurm-check: array task {victim} cancelled after {done} of its episodes, {left} of {all} \
         rows written; the merge did not run"
    );
    let again = cluster.submit_table(root, &out, options)?;
    cluster.wait(&again)?;
    cluster.expect_completed(&again)?;
    same_files(single, &out, "table after the fault")?;
    println!("slurm-check: resubmitted, the table is the single run's: every row once");
    Ok(())
}

/// A small rope collection sharded into 2 array tasks and merged, against the unsharded run.
fn collection(root: &Path, cluster: &Cluster) -> Result<()> {
    let options = ["--task", "rope", "--episodes", "6", "--steps", "10"];
    let single = cluster.dir.join("rope-single.safetensors");
    let subdiff = root.join("target").join("release").join("subdiff");
    let mut collect = Command::new(&subdiff);
    collect
        .arg("collect")
        .args(options)
        .args(["--threads", "1", "--out"])
        .arg(&single)
        .env("SUBDIFF_RUNS", cluster.dir.join("runs"));
    run(&mut collect)?;
    let merged = cluster.dir.join("rope-slurm.safetensors");
    let mut submit = Command::new(root.join("scripts/slurm/submit-collect.sh"));
    submit.arg("2").arg(&merged).args(options);
    let jobs = cluster.submitted(submit.current_dir(root))?;
    cluster.wait(&jobs)?;
    cluster.expect_completed(&jobs)?;
    ensure!(
        std::fs::read(&single)? == std::fs::read(&merged)?,
        "{} differs from the unsharded {}",
        merged.display(),
        single.display()
    );
    println!(
        "slurm-check: the collection in 2 array tasks and a merge is the unsharded one, byte for byte"
    );
    Ok(())
}

/// The table with `options` in one process into `out`.
fn table_single(root: &Path, cluster: &Cluster, out: &Path, options: &[String]) -> Result<()> {
    let subdiff = root.join("target").join("release").join("subdiff");
    let mut table = Command::new(subdiff);
    table
        .arg("table")
        .args(options)
        .args(["--threads", &TASK_CPUS.to_string(), "--out"])
        .arg(out)
        .env("SUBDIFF_RUNS", cluster.dir.join("runs-single"))
        .stdout(Stdio::null());
    run(&mut table)
}

/// Every row file under `out`, relative to it.
fn rows(out: &Path) -> Result<Vec<PathBuf>> {
    Ok(files(out)?
        .into_iter()
        .filter(|f| f.extension().is_some_and(|e| e == "csv"))
        .collect())
}

/// Every file under `dir`, relative to it, sorted (none if `dir` is missing).
fn files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(folder) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&folder) else {
            continue;
        };
        for entry in entries {
            let path = entry?.path();
            if path.is_dir() {
                stack.push(path);
            } else {
                found.push(path.strip_prefix(dir)?.to_path_buf());
            }
        }
    }
    found.sort();
    Ok(found)
}

/// That `b` holds the same rows and table.md as `a`, byte for byte.
fn same_files(a: &Path, b: &Path, what: &str) -> Result<()> {
    let compared = |dir: &Path| -> Result<Vec<PathBuf>> {
        Ok(files(dir)?
            .into_iter()
            .filter(|f| f.extension().is_some_and(|e| e == "csv" || e == "md"))
            .collect())
    };
    let (left, right) = (compared(a)?, compared(b)?);
    ensure!(
        left == right,
        "{what}: {} has {left:?}, {} has {right:?}",
        a.display(),
        b.display()
    );
    for file in &left {
        ensure!(
            std::fs::read(a.join(file))? == std::fs::read(b.join(file))?,
            "{what}: {} differs from {}",
            b.join(file).display(),
            a.join(file).display()
        );
    }
    Ok(())
}

/// An array job and the merge after it.
struct Jobs {
    array: String,
    merge: String,
}

/// The running daemons and their state folder.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    cpus: usize,
}

impl Cluster {
    /// Writes the munge key and `slurm.conf` in `dir` (emptied first), starts munged,
    /// slurmctld and slurmd, and waits for the node to be idle.
    fn start(dir: &Path) -> Result<Self> {
        if dir.exists() {
            std::fs::remove_dir_all(dir).with_context(|| format!("emptying {}", dir.display()))?;
        }
        for sub in ["state", "spool", "log", "munge", "out", "tmp"] {
            std::fs::create_dir_all(dir.join(sub))?;
        }
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let cluster = Self {
            dir: dir.to_path_buf(),
            conf: dir.join("slurm.conf"),
            cpus,
        };
        // From here on, Drop stops whatever started.
        let munge = dir.join("munge");
        let mut key = vec![0u8; 1024];
        std::fs::File::open("/dev/urandom")?.read_exact(&mut key)?;
        write_private(&munge.join("munge.key"), &key)?;
        set_mode(&munge, 0o700)?;
        std::fs::write(&cluster.conf, cluster.config()?)?;
        let path = |name: &str| dir.join(name).display().to_string();
        run(Command::new("munged")
            .arg(format!("--key-file={}", path("munge/munge.key")))
            .arg(format!("--socket={}", path("munge/munge.socket")))
            .arg(format!("--pid-file={}", path("munge/munged.pid")))
            .arg(format!("--log-file={}", path("log/munged.log")))
            .arg(format!("--seed-file={}", path("munge/seed")))
            .arg("--force"))
        .with_context(|| format!("starting munged (log: {})", path("log/munged.log")))?;
        for daemon in ["slurmctld", "slurmd"] {
            run(&mut cluster.command(daemon)).with_context(|| {
                format!(
                    "starting {daemon} (log: {})",
                    path(&format!("log/{daemon}.log"))
                )
            })?;
        }
        let started = Instant::now();
        loop {
            let state = output(cluster.command("sinfo").args(["-h", "-o", "%T"]));
            if state.as_deref().is_ok_and(|s| s.trim() == "idle") {
                return Ok(cluster);
            }
            if started.elapsed() > Duration::from_secs(60) {
                bail!(
                    "the node is not idle after 60 s ({}): see {} and {}",
                    state.unwrap_or_else(|e| e.to_string()).trim(),
                    path("log/slurmctld.log"),
                    path("log/slurmd.log")
                );
            }
            std::thread::sleep(Duration::from_millis(500));
        }
    }

    /// `slurm.conf` for this machine: one node with its CPUs and memory, `cons_tres`, the
    /// state under the check's folder, job completion records in a text file for `sacct -c`.
    fn config(&self) -> Result<String> {
        let host = output(Command::new("hostname").arg("-s"))?
            .trim()
            .to_string();
        let meminfo = std::fs::read_to_string("/proc/meminfo")?;
        let total_kib: u64 = meminfo
            .lines()
            .find_map(|l| l.strip_prefix("MemTotal:"))
            .and_then(|v| v.split_whitespace().next()?.parse().ok())
            .context("no MemTotal in /proc/meminfo")?;
        let memory_mib = (total_kib / 1024).saturating_sub(1024);
        let d = |name: &str| self.dir.join(name).display().to_string();
        Ok(format!(
            "ClusterName=subdiff-check\n\
             SlurmctldHost={host}\n\
             SlurmUser=root\n\
             SlurmdUser=root\n\
             AuthType=auth/munge\n\
             AuthInfo=socket={socket}\n\
             CredType=cred/munge\n\
             StateSaveLocation={state}\n\
             SlurmdSpoolDir={spool}\n\
             SlurmctldPidFile={ctld_pid}\n\
             SlurmdPidFile={d_pid}\n\
             SlurmctldLogFile={ctld_log}\n\
             SlurmdLogFile={d_log}\n\
             SlurmctldPort=16817\n\
             SlurmdPort=16818\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_CPU_Memory\n\
             JobCompType=jobcomp/filetxt\n\
             JobCompLoc={jobcomp}\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             MpiDefault=none\n\
             ReturnToService=2\n\
             NodeName={host} CPUs={cpus} RealMemory={memory_mib} State=UNKNOWN\n\
             PartitionName=check Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
            socket = d("munge/munge.socket"),
            state = d("state"),
            spool = d("spool"),
            ctld_pid = d("slurmctld.pid"),
            d_pid = d("slurmd.pid"),
            ctld_log = d("log/slurmctld.log"),
            d_log = d("log/slurmd.log"),
            jobcomp = d("jobcomp.txt"),
            cpus = self.cpus,
        ))
    }

    /// `scripts/slurm/submit.sh 2 <options> --out <out>`, each task on [`TASK_CPUS`].
    fn submit_table(&self, root: &Path, out: &Path, options: &[String]) -> Result<Jobs> {
        let mut submit = Command::new(root.join("scripts/slurm/submit.sh"));
        submit
            .arg("2")
            .args(options)
            .arg("--out")
            .arg(out)
            .current_dir(root);
        self.submitted(&mut submit)
    }

    /// Runs a submit script with this cluster's environment and reads the job ids it prints
    /// (`job A (…); merge: job M …`).
    fn submitted(&self, submit: &mut Command) -> Result<Jobs> {
        let said = output(
            submit
                .env("SLURM_CONF", &self.conf)
                .env("TASK_CPUS", TASK_CPUS.to_string())
                .env("TASK_MEM", "4G")
                .env("SLURM_OUT", self.dir.join("out"))
                .env("TMPDIR", self.dir.join("tmp")),
        )?;
        print!("{said}");
        let ids: Vec<&str> = said
            .split_whitespace()
            .filter(|w| w.chars().all(|c| c.is_ascii_digit()))
            .collect();
        match ids.as_slice() {
            [array, .., merge] => Ok(Jobs {
                array: array.to_string(),
                merge: merge.to_string(),
            }),
            _ => bail!("no job ids in the submit script's output: {said}"),
        }
    }

    /// Waits (at most 30 minutes) until neither job is queued or running.
    fn wait(&self, jobs: &Jobs) -> Result<()> {
        let started = Instant::now();
        loop {
            let queued = output(
                self.command("squeue")
                    .args(["-h", "-o", "%i %T", "-j"])
                    .arg(format!("{},{}", jobs.array, jobs.merge)),
            )?;
            let waiting = !queued.trim().is_empty();
            if !waiting {
                return Ok(());
            }
            if started.elapsed() > Duration::from_secs(1800) {
                bail!("jobs still queued after 30 minutes:\n{queued}");
            }
            std::thread::sleep(Duration::from_millis(500));
        }
    }

    /// That every array task and the merge of `jobs` completed, each task on [`TASK_CPUS`].
    fn expect_completed(&self, jobs: &Jobs) -> Result<()> {
        let records = self.records()?;
        let mine: Vec<&BTreeMap<String, String>> = records
            .iter()
            .filter(|r| {
                r.get("ArrayJobId") == Some(&jobs.array) || r.get("JobId") == Some(&jobs.merge)
            })
            .collect();
        ensure!(
            mine.len() == 3,
            "expected 2 array tasks and a merge: {mine:?}"
        );
        for record in mine {
            if record.get("JobState").map(String::as_str) != Some("COMPLETED") {
                let job = match record.get("ArrayTaskId") {
                    Some(task) if record.get("ArrayJobId") == Some(&jobs.array) => {
                        format!("{}_{task}", jobs.array)
                    }
                    _ => jobs.merge.clone(),
                };
                bail!(
                    "job {job}: {}, exit code {}; its log:\n{}",
                    record.get("JobState").map_or("?", String::as_str),
                    record.get("ExitCode").map_or("?", String::as_str),
                    self.log(&job)
                );
            }
            if record.get("ArrayJobId") == Some(&jobs.array) {
                ensure!(
                    record.get("ProcCnt") == Some(&TASK_CPUS.to_string()),
                    "an array task on other than {TASK_CPUS} CPUs: {record:?}"
                );
            }
        }
        Ok(())
    }

    /// The log of `job` (`<array>_<task>` or an id), whatever script wrote it.
    fn log(&self, job: &str) -> String {
        files(&self.dir.join("out"))
            .unwrap_or_default()
            .into_iter()
            .find(|f| f.to_string_lossy().ends_with(&format!("-{job}.out")))
            .and_then(|f| std::fs::read_to_string(self.dir.join("out").join(f)).ok())
            .unwrap_or_else(|| {
                format!(
                    "(no log of job {job} in {})",
                    self.dir.join("out").display()
                )
            })
    }

    /// Each finished job's state, by `<array>_<task>` for array tasks and the id otherwise.
    fn states(&self) -> Result<BTreeMap<String, String>> {
        Ok(self
            .records()?
            .into_iter()
            .map(|r| {
                let id = match (r.get("ArrayJobId"), r.get("ArrayTaskId")) {
                    (Some(array), Some(task)) if array != "0" => format!("{array}_{task}"),
                    _ => r.get("JobId").cloned().unwrap_or_default(),
                };
                (id, r.get("JobState").cloned().unwrap_or_default())
            })
            .collect())
    }

    /// The job completion records (`key=value` fields, one job a line).
    fn records(&self) -> Result<Vec<BTreeMap<String, String>>> {
        let text = std::fs::read_to_string(self.dir.join("jobcomp.txt")).unwrap_or_default();
        Ok(text
            .lines()
            .map(|line| {
                line.split_whitespace()
                    .filter_map(|f| f.split_once('='))
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect()
            })
            .collect())
    }

    /// Prints `sacct`'s table of every job, from the completion records.
    fn sacct(&self) -> Result<()> {
        let table = output(
            self.command("sacct")
                .args(["-c", "--format=JobID,JobName%22,State,AllocCPUS,Start,End"])
                .stderr(Stdio::null()),
        )?;
        print!("{table}");
        Ok(())
    }

    /// Prints `sinfo`'s view of the node.
    fn sinfo(&self) -> Result<()> {
        print!("{}", output(&mut self.command("sinfo"))?);
        Ok(())
    }

    /// `program` (a Slurm daemon or client) told this cluster's `slurm.conf`.
    fn command(&self, program: &str) -> Command {
        let mut command = Command::new(program);
        command.env("SLURM_CONF", &self.conf);
        command
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for pid_file in ["slurmd.pid", "slurmctld.pid", "munge/munged.pid"] {
            let Ok(pid) = std::fs::read_to_string(self.dir.join(pid_file)) else {
                continue;
            };
            let pid = pid.trim().to_string();
            let _ = Command::new("kill").arg(&pid).status();
            let gone = Instant::now();
            while Path::new(&format!("/proc/{pid}")).exists()
                && gone.elapsed() < Duration::from_secs(15)
            {
                std::thread::sleep(Duration::from_millis(100));
            }
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Whether `binary` is on the PATH.
fn on_path(binary: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|path| {
        std::env::split_paths(&path).any(|dir| dir.join(binary).is_file())
            || Path::new("/usr/sbin").join(binary).is_file()
    })
}

/// Writes `bytes` to `path` readable by its owner alone (munged refuses a looser key).
fn write_private(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes)?;
    set_mode(path, 0o600)
}

fn set_mode(path: &Path, mode: u32) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode))
        .with_context(|| format!("setting the mode of {}", path.display()))
}

/// Runs `command`, an error with its output if it fails.
fn run(command: &mut Command) -> Result<()> {
    output(command).map(drop)
}

/// Runs `command` and returns its standard output; an error with its output if it fails.
fn output(command: &mut Command) -> Result<String> {
    let out = command
        .output()
        .with_context(|| format!("cannot run {:?}", command.get_program()))?;
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    ensure!(
        out.status.success(),
        "{:?} failed: {stdout}{}",
        command.get_program(),
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(stdout)
}
