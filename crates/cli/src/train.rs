//! `subdiff train`: trains the reachability model from a dataset, with a progress bar, a loss
//! curve, checkpoints and resumption, then prints its evaluation on held-out trajectories.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use candle_core::Device;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Deserialize;
use subdiff_dataset::Dataset;
use subdiff_reachability::{ReachabilityConfig, Trainer, evaluate};

/// Options of `subdiff train`.
#[derive(clap::Args)]
pub struct TrainArgs {
    /// The task (names the default dataset and run folder).
    #[arg(long)]
    task: String,
    /// The training config (TOML; default: assets/configs/default.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The dataset (default: runs/data/<task>.safetensors).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// The run folder (default: runs/train/<task>); a run there resumes.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// The training config file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TrainConfig {
    /// Steps between checkpoints.
    #[serde(default = "default_checkpoint_every")]
    checkpoint_every: usize,
    /// The reachability model.
    #[serde(default)]
    reachability: ReachabilityConfig,
}

fn default_checkpoint_every() -> usize {
    500
}

/// Trains (or resumes), then evaluates.
pub fn run(args: &TrainArgs) -> Result<()> {
    let config_path = args
        .config
        .clone()
        .unwrap_or_else(|| PathBuf::from("assets/configs/default.toml"));
    let text = std::fs::read_to_string(&config_path)
        .with_context(|| format!("reading {}", config_path.display()))?;
    let config: TrainConfig = toml::from_str(&text)
        .with_context(|| format!("{}: invalid training config", config_path.display()))?;
    let dataset_path = args
        .dataset
        .clone()
        .unwrap_or_else(|| Path::new("runs/data").join(format!("{}.safetensors", args.task)));
    let dataset = Dataset::read(&dataset_path)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs/train").join(&args.task));
    let dir = out.join("reachability");
    let device = Device::Cpu;
    let mut trainer = if dir.join("checkpoint.toml").exists() {
        let trainer = Trainer::resume(&dir, &dataset, &device)?;
        anyhow::ensure!(
            trainer.model().config() == &config.reachability,
            "{} holds a run with another config; remove it or pick another --out",
            dir.display()
        );
        println!("resuming {} at step {}", dir.display(), trainer.steps());
        trainer
    } else {
        Trainer::new(&config.reachability, &dataset, &device)?
    };
    println!(
        "reachability: {} parameters, {} bins, {} steps of {} pairs from {} ({} trajectories)",
        trainer.model().params().count(),
        config.reachability.bins,
        config.reachability.steps,
        config.reachability.batch_size,
        dataset_path.display(),
        dataset.len()
    );
    let total = config.reachability.steps as u64;
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template(
            "reachability [{bar:30}] {pos}/{len} steps, loss {msg}, {elapsed} elapsed, ETA {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_position(trainer.steps());
    let losses_path = dir.join("losses.csv");
    let mut losses = std::fs::read_to_string(&losses_path).unwrap_or_else(|_| "step,loss\n".into());
    let began = Instant::now();
    let start = trainer.steps();
    while trainer.steps() < total {
        let loss = trainer.step()?;
        anyhow::ensure!(
            loss.is_finite(),
            "the loss became {loss} at step {}",
            trainer.steps()
        );
        losses += &format!("{},{loss}\n", trainer.steps());
        bar.set_message(format!("{loss:.3}"));
        bar.set_position(trainer.steps());
        if trainer.steps() % config.checkpoint_every as u64 == 0 || trainer.steps() == total {
            trainer.save(&dir)?;
            let partial = losses_path.with_extension("partial");
            std::fs::write(&partial, &losses)?;
            std::fs::rename(&partial, &losses_path)?;
        }
    }
    bar.finish_and_clear();
    let trained = trainer.steps() - start;
    if trained > 0 {
        let seconds = began.elapsed().as_secs_f64();
        println!(
            "trained {trained} steps in {seconds:.1} s ({:.1} ms a step); checkpoint in {}",
            1e3 * seconds / trained as f64,
            dir.display()
        );
    }
    println!("validation of the soft-minimum temperature α (held-out pairs):");
    for alpha in [1.0, 2.0, 4.0, 8.0, 16.0] {
        let e = evaluate(&trainer.model().with_temperature(alpha), &dataset, 4000, 1)?;
        println!(
            "  α = {alpha:>4}: MAE {:5.2} steps ({:3.0}% better than a constant), precision {:.2}, recall {:.2}",
            e.mae,
            100.0 * e.improvement(),
            e.precision,
            e.recall
        );
    }
    let e = evaluate(trainer.model(), &dataset, 4000, 1)?;
    println!(
        "with the configured α = {}: held-out pairs under {} steps apart ({}): MAE {:.2} steps vs {:.2} for the best constant ({:.0}% better; target 30%)",
        config.reachability.temperature,
        config.reachability.bins,
        e.pairs,
        e.mae,
        e.constant_mae,
        100.0 * e.improvement()
    );
    println!(
        "reachable (d̂ < {}): precision {:.2}, recall {:.2} (target 0.8 each)",
        config.reachability.horizon, e.precision, e.recall
    );
    Ok(())
}
