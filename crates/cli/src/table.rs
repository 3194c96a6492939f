//! `subdiff table`: the paper's Table 1 as one command. Runs methods × tasks × test sets ×
//! seeds (or one shard of them) through [`subdiff_experiment::table`], which keeps each
//! episode's row in small CSV files, then rebuilds `table.md` and the charts from every row
//! there is ([`subdiff_report::table`]). A pair whose row holds today's key (the episode store's key:
//! method, config, models, pair, seed, length) is not run again, so the table accumulates
//! across runs, shards and machines.

use std::path::{Path, PathBuf};

use anyhow::Result;
use indicatif::ProgressBar;
use subdiff_experiment::rows::Unit;
use subdiff_experiment::table::{self, Setting};
use subdiff_experiment::{Variant, runs, variant};
use subdiff_nn::KernelLevel;
use subdiff_tasks::EpisodeRecord;

use crate::episodes;
use crate::eval::steps_bar;

/// Options of `subdiff table`.
#[derive(clap::Args)]
pub struct TableArgs {
    /// The table's rows (comma-separated): subgoal-diffuser (Ours), diffusion-policy,
    /// decision-diffuser, mppi, the ablations receding-horizon, fixed-horizon,
    /// no-coarse-to-fine and no-redistribution, and the control rows straight-line and oracle (default: Table 1's rows
    /// whose models are shipped for the task).
    #[arg(long, value_delimiter = ',', value_parser = variant::parse)]
    methods: Vec<&'static Variant>,
    /// Tasks (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "rope,notebook")]
    tasks: Vec<String>,
    /// Test sets (comma-separated): `authored` (assets/testsets/<task>.toml, the paper's 10
    /// pairs) or S for assets/testsets/<task>-S.toml.
    #[arg(long, value_delimiter = ',', default_value = "authored")]
    sets: Vec<String>,
    /// Only the pairs with these names (comma-separated), in every set.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Seeds, each added to every pair's own (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
    seeds: Vec<u64>,
    /// Run only shard I of N (I from 0): every N-th unit of work (a task, set, row and
    /// seed), starting at the I-th. Shards write separate row files and leave the table to
    /// `--report-only` (with the same options), which rebuilds it from all the rows there are.
    #[arg(long, value_parser = crate::shard::parse)]
    shard: Option<(usize, usize)>,
    /// Run nothing: rebuild table.md and the charts from the rows.
    #[arg(long)]
    report_only: bool,
    /// The kernel level of the rows (default: this build's on this CPU, x86-64-v3 on every
    /// x86-64 CPU with AVX2 and FMA). With --report-only, the level whose rows to show: any
    /// machine rebuilds the table of rows another level made. Else the level to run at,
    /// checked before anything runs: x86-64-v4 (AVX-512) needs a build with the feature
    /// `avx512` on a CPU with AVX-512 (`cargo xtask table --kernels x86-64-v4` makes one).
    #[arg(long, env = "SUBDIFF_KERNELS", value_name = "LEVEL")]
    kernels: Option<KernelLevel>,
    /// A smoke test: the first pair of each set, seed 0, 3 control steps, into
    /// runs/table-quick.
    #[arg(long)]
    quick: bool,
    /// Control steps per episode (default: each task's limit).
    #[arg(long)]
    steps: Option<usize>,
    /// The planner config every row starts from, an ablation's file read over it (default:
    /// assets/configs/planner.toml, with the task's own planner-<task>.toml read over it for
    /// the Subgoal Diffuser's rows where the task has one).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Rollout threads; 0 = one per core.
    #[arg(long, default_value_t = 0, value_parser = crate::threads::parse)]
    threads: usize,
    /// The rows' folder, where table.md goes too (default: results/table in the workspace;
    /// with --quick, runs/table-quick).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// The workspace's `results/table`.
fn default_out() -> PathBuf {
    let assets = subdiff_tasks::assets_dir();
    assets
        .parent()
        .map_or_else(|| PathBuf::from("results"), Path::to_path_buf)
        .join("results")
        .join("table")
}

/// The run's progress: a bar over its control steps, a line an episode.
struct Bar(ProgressBar);

impl table::Progress for Bar {
    fn start(&mut self, steps: u64) {
        self.0.set_length(steps);
    }

    fn advance(&mut self, position: u64, message: &str) {
        self.0.set_position(position);
        self.0.set_message(message.to_string());
    }

    fn episode(&mut self, unit: &Unit, record: &EpisodeRecord, kept: bool) {
        let line = episodes::line(record, unit.seed, None, kept);
        self.0
            .suspend(|| say!("{} {}: {line}", unit.task, unit.variant.name));
    }
}

/// Runs the table's units (or a shard of them), then rebuilds the report.
pub fn run(args: &TableArgs) -> Result<()> {
    let quick = args.quick;
    let setting = Setting {
        out: args.out.clone().unwrap_or_else(|| {
            if quick {
                runs("table-quick")
            } else {
                default_out()
            }
        }),
        steps: args.steps.or(quick.then_some(3)),
        config: args.config.clone(),
        first_pair: quick,
        only: args.only.clone(),
        episodes: runs("table"),
    };
    if !args.report_only {
        crate::kernels::check(args.kernels)?;
        let seeds = if quick { vec![0] } else { args.seeds.clone() };
        anyhow::ensure!(!seeds.is_empty(), "--seeds needs at least one seed");
        let units = table::units(&args.tasks, &args.sets, &args.methods, &seeds, args.shard);
        if let Some((i, n)) = args.shard {
            say!("shard {i}/{n}: {} units of work", units.len());
        }
        let mut bar = Bar(steps_bar(0));
        table::run(&setting, &units, args.threads, &mut bar)?;
        bar.0.finish_and_clear();
        if args.shard.is_some() {
            say!(
                "rows in {}; `--report-only` with the same options rebuilds the table once every shard is done",
                setting.out.display()
            );
            return Ok(());
        }
    }
    let level = args.kernels.unwrap_or_else(KernelLevel::detect);
    let written = subdiff_report::table::write(&setting, level)?;
    say!("wrote {}", written.display());
    Ok(())
}
