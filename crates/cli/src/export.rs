//! `subdiff export`: a training run's inference export, what the planner needs and nothing
//! else (EMA weights, normalisers, configs; no optimiser moments), with a `provenance.toml`
//! naming the command, the training config, the commit and the kernel level that made it: in
//! the export folder for the Subgoal Diffuser's two models, in `diffusion-policy/` or
//! `decision-diffuser/` for a baseline.

use std::path::PathBuf;
use std::process::Command;

use subdiff_baselines::{DecisionDiffuser, DiffusionPolicy, export};

use anyhow::{Context, Result};
use serde::Serialize;
use subdiff_planner::Method;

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
    /// Whose models: subgoal-diffuser (`diffuser/` and `reachability/`), diffusion-policy
    /// (`diffusion-policy/`) or decision-diffuser (`decision-diffuser/`).
    #[arg(long, default_value = "subgoal-diffuser")]
    method: Method,
}

#[derive(Serialize)]
struct Provenance {
    task: String,
    trained_with: String,
    commit: String,
    /// The kernel level the models were trained at, as their checkpoints record it.
    #[serde(skip_serializing_if = "Option::is_none")]
    kernels: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    diffuser_step: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    reachability_step: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    policy_step: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    decision_step: Option<u64>,
    config_file: String,
    config: String,
}

/// Exports the method's models and writes the provenance.
pub fn run(args: &ExportArgs) -> Result<()> {
    let folders = args.method.folders();
    anyhow::ensure!(
        !folders.is_empty(),
        "{} has no trained model to export",
        args.method
    );
    let run = args.run.clone().unwrap_or_else(|| default_run(&args.task));
    let config = std::fs::read_to_string(&args.config)
        .with_context(|| format!("reading {}", args.config.display()))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    for &folder in folders {
        let (from, to) = (run.join(folder), args.out.join(folder));
        match folder {
            "diffuser" => subdiff_diffusion::export(&from, &to)?,
            "reachability" => subdiff_reachability::export(&from, &to)?,
            "diffusion-policy" => export::<DiffusionPolicy>(&from, &to)?,
            _ => export::<DecisionDiffuser>(&from, &to)?,
        }
    }
    let step = |stage: &str| -> Result<Option<u64>> {
        if !folders.contains(&stage) {
            return Ok(None);
        }
        let path = args.out.join(stage).join("checkpoint.toml");
        let header: toml::Table = toml::from_str(&std::fs::read_to_string(&path)?)
            .with_context(|| format!("{}", path.display()))?;
        Ok(Some(
            header
                .get("step")
                .and_then(toml::Value::as_integer)
                .unwrap_or(0) as u64,
        ))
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
    let mut levels = Vec::new();
    for folder in folders {
        if let Some(level) = subdiff_nn::checkpoint::trained_at(&args.out.join(folder))? {
            levels.push(level.name());
        }
    }
    levels.dedup();
    let provenance = Provenance {
        task: args.task.clone(),
        trained_with: args.trained_with.clone(),
        commit,
        kernels: (!levels.is_empty()).then(|| levels.join(", ")),
        diffuser_step: step("diffuser")?,
        reachability_step: step("reachability")?,
        policy_step: step("diffusion-policy")?,
        decision_step: step("decision-diffuser")?,
        config_file: args.config.display().to_string(),
        config,
    };
    let path = match args.method {
        Method::SubgoalDiffuser => args.out.join("provenance.toml"),
        _ => args.out.join(folders[0]).join("provenance.toml"),
    };
    subdiff_report::write_file(&path, toml::to_string(&provenance)?.as_bytes())?;
    let steps: Vec<String> = folders
        .iter()
        .map(|f| format!("{f} at step {}", step(f).ok().flatten().unwrap_or(0)))
        .collect();
    say!(
        "exported {} to {} ({}); provenance in {}",
        run.display(),
        args.out.display(),
        steps.join(", "),
        path.display()
    );
    Ok(())
}
