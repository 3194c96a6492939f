//! `subdiff export`: a training run's inference export, what the planner needs and nothing
//! else (EMA weights, normalisers, configs; no optimiser moments), with a `provenance.toml`
//! naming the command, the training config and the commit that made it.

use std::path::PathBuf;
use std::process::Command;

use anyhow::{Context, Result};
use serde::Serialize;

use crate::report;
use crate::train::default_run;

/// Options of `subdiff export`.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// The task (names the default run).
    #[arg(long)]
    task: String,
    /// The training run (default: runs/train/<task>).
    #[arg(long)]
    run: Option<PathBuf>,
    /// The command that trained the run, recorded in the provenance.
    #[arg(long)]
    trained_with: String,
    /// The training config file, copied into the provenance.
    #[arg(long)]
    config: PathBuf,
    /// The export folder (e.g. assets/checkpoints/<task>).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Serialize)]
struct Provenance {
    task: String,
    trained_with: String,
    commit: String,
    diffuser_step: u64,
    reachability_step: u64,
    config_file: String,
    config: String,
}

/// Exports both models and writes the provenance.
pub fn run(args: &ExportArgs) -> Result<()> {
    let run = args.run.clone().unwrap_or_else(|| default_run(&args.task));
    let config = std::fs::read_to_string(&args.config)
        .with_context(|| format!("reading {}", args.config.display()))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    subdiff_diffusion::export(&run.join("diffuser"), &args.out.join("diffuser"))?;
    subdiff_reachability::export(&run.join("reachability"), &args.out.join("reachability"))?;
    let step = |stage: &str| -> Result<u64> {
        let path = args.out.join(stage).join("checkpoint.toml");
        let header: toml::Table = toml::from_str(&std::fs::read_to_string(&path)?)
            .with_context(|| format!("{}", path.display()))?;
        Ok(header
            .get("step")
            .and_then(toml::Value::as_integer)
            .unwrap_or(0) as u64)
    };
    let commit = Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map_or_else(
            || "unknown".into(),
            |o| String::from_utf8_lossy(&o.stdout).trim().to_string(),
        );
    let provenance = Provenance {
        task: args.task.clone(),
        trained_with: args.trained_with.clone(),
        commit,
        diffuser_step: step("diffuser")?,
        reachability_step: step("reachability")?,
        config_file: args.config.display().to_string(),
        config,
    };
    let path = args.out.join("provenance.toml");
    report::atomic_write(&path, toml::to_string(&provenance)?.as_bytes())?;
    say!(
        "exported {} to {} (diffuser at step {}, reachability at step {}); provenance in {}",
        run.display(),
        args.out.display(),
        provenance.diffuser_step,
        provenance.reachability_step,
        path.display()
    );
    Ok(())
}
