//! `subdiff`: the Subgoal Diffuser's command line. Argument parsing and reporting only; the
//! algorithms live in the library crates.

#[macro_use]
mod output;

mod account;
mod collect;
mod demo;
mod episodes;
mod eval;
mod export;
mod kernels;
mod migrate;
mod paths;
mod sample;
mod shard;
mod table;
mod testset;
mod threads;
mod train;

use clap::{Parser, Subcommand};

/// The Subgoal Diffuser: coarse-to-fine subgoal chains guiding MPPI in MuJoCo.
#[derive(Parser)]
#[command(name = "subdiff", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Where a method's notebook episodes end, from their kept records.
    Account(account::AccountArgs),
    /// Collect the random-policy dataset of a task.
    Collect(collect::CollectArgs),
    /// How near a dataset's states come to a task's test goals.
    Coverage(collect::CoverageArgs),
    /// Merge dataset shards of one collection run.
    Merge(collect::MergeArgs),
    /// Record the task and its model's fingerprint in checkpoints saved without them.
    Migrate(migrate::MigrateArgs),
    /// Run the Subgoal Diffuser on one rope test pair and plot what happened.
    Demo(demo::DemoArgs),
    /// Export a training run's models for inference (what the planner loads).
    Export(export::ExportArgs),
    /// Run a method on a task's test pairs and report the paper's metric.
    Eval(eval::EvalArgs),
    /// Sample subgoal chains for a task's test pairs from a trained diffuser.
    Sample(sample::SampleArgs),
    /// Train the reachability model and the subgoal diffuser on a dataset (resumes a run).
    Train(train::TrainArgs),
    /// The paper's Table 1: methods × tasks × test sets × seeds, rows kept, table.md rebuilt.
    Table(table::TableArgs),
    /// Regenerate a task's test pairs by simulation.
    Testset(testset::TestSetArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Account(args) => account::run(&args),
        Command::Collect(args) => collect::run(&args),
        Command::Merge(args) => collect::merge(&args),
        Command::Migrate(args) => migrate::run(&args),
        Command::Coverage(args) => collect::coverage_report(&args),
        Command::Demo(args) => demo::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Table(args) => table::run(&args),
        Command::Testset(args) => testset::run(&args),
        Command::Sample(args) => sample::run(&args),
        Command::Train(args) => train::run(&args),
    };
    if let Err(err) = result {
        eprintln!("error: {}", message(&err));
        std::process::exit(1);
    }
}

/// The error and its causes on one line, each cause once: a cause whose text the line already
/// holds (an error that prints its own source) is not repeated.
fn message(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if !line.contains(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
    }
    line
}
