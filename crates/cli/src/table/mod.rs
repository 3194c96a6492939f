//! `subdiff table`: the paper's Table 1 as one command. Runs methods × tasks × test sets ×
//! seeds (or one shard of them), keeps each episode's row in small CSV files ([`rows`]),
//! then rebuilds `table.md` and the charts from every row there is ([`markdown`]). A pair
//! whose row holds today's key (the kept episodes' key: method, config, models, pair, seed,
//! length) is not run again, so the table accumulates across runs, shards and machines.

mod entries;
mod markdown;
mod rows;
mod stats;

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use subdiff_nn::KernelLevel;
use subdiff_tasks::{Task, TestSet, task_by_name};

use crate::episodes::{self, Episodes};
use crate::eval::steps_bar;
use crate::kept::Keeper;
use crate::runs::runs;
use entries::{ENTRIES, Entry};
use rows::{Row, Unit};

/// Options of `subdiff table`.
#[derive(clap::Args)]
pub struct TableArgs {
    /// The table's rows (comma-separated): subgoal-diffuser (Ours), diffusion-policy,
    /// decision-diffuser, mppi, the ablations receding-horizon, fixed-horizon,
    /// no-coarse-to-fine and no-redistribution, and the control rows straight-line and oracle (default: Table 1's rows
    /// whose models are shipped for the task).
    #[arg(long, value_delimiter = ',', value_parser = entries::parse)]
    methods: Vec<&'static Entry>,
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

/// What the run and the report share: where rows are, how long episodes are, the config.
struct Setting {
    out: PathBuf,
    steps: Option<usize>,
    /// The base planner config's file, if one was given for every task.
    config: Option<PathBuf>,
    /// Only the first pair of each set.
    first_pair: bool,
    /// Only the pairs with these names (none: every pair).
    only: Vec<String>,
}

impl Setting {
    fn steps(&self, task: &dyn Task) -> usize {
        self.steps.unwrap_or(task.episode_limit())
    }

    /// The files of the planner config `entry`'s row on `task` starts from.
    fn base(&self, task: &dyn Task, entry: &Entry) -> Vec<PathBuf> {
        match &self.config {
            Some(config) => vec![config.clone()],
            None => subdiff_planner::chosen_config_files(task.name(), entry.method),
        }
    }

    /// The pairs of `set` on `task`.
    fn pairs(&self, task: &dyn Task, set: &str) -> Result<TestSet> {
        let named = !set.is_empty()
            && set
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
        if !named {
            bail!("test set `{set}`: a set is `authored` or a file suffix of a-z, 0-9 and -");
        }
        let path = if set == "authored" {
            task.test_set_path()
        } else {
            subdiff_tasks::assets_dir()
                .join("testsets")
                .join(format!("{}-{set}.toml", task.name()))
        };
        let mut pairs = crate::eval::read_pairs(task, Some(&path), &self.only)?;
        if self.first_pair {
            pairs.pairs.truncate(1);
        }
        Ok(pairs)
    }

    /// The keeper of a row's episodes on a task and set (its models), in
    /// runs/table/<task>-<set>-<row>.
    fn keeper(&self, task: &dyn Task, set: &str, entry: &Entry) -> Result<Keeper> {
        let kept = runs(&format!(
            "table/{}-{set}-{}/episodes",
            task.name(),
            entry.name
        ));
        let config = entry.config(&self.base(task, entry))?;
        Keeper::new(
            &kept,
            task,
            entry.method,
            &config,
            &entry.models(task.name()),
        )
    }

    /// A row's episodes on a task and set.
    fn episodes<'a>(
        &self,
        task: &'a dyn Task,
        set: &str,
        entry: &Entry,
        threads: usize,
    ) -> Result<Episodes<'a>> {
        let keeper = self.keeper(task, set, entry)?;
        let (config, models) = (
            entry.config(&self.base(task, entry))?,
            entry.models(task.name()),
        );
        let steps = self.steps(task);
        Episodes::new(task, entry.method, &config, &models, threads, keeper, steps)
    }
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
    };
    if !args.report_only {
        let seeds = if quick { vec![0] } else { args.seeds.clone() };
        anyhow::ensure!(!seeds.is_empty(), "--seeds needs at least one seed");
        let mut units = Vec::new();
        for task in &args.tasks {
            for set in &args.sets {
                // By default, Table 1's rows whose models are shipped for this task.
                let methods: Vec<&'static Entry> = if args.methods.is_empty() {
                    ENTRIES.iter().filter(|e| e.by_default(task)).collect()
                } else {
                    args.methods.clone()
                };
                for &entry in &methods {
                    units.extend(seeds.iter().map(|&seed| Unit {
                        task: task.clone(),
                        set: set.clone(),
                        entry,
                        seed,
                    }));
                }
            }
        }
        if let Some((i, n)) = args.shard {
            units = units.into_iter().skip(i).step_by(n).collect();
            say!("shard {i}/{n}: {} units of work", units.len());
        }
        run_units(&setting, &units, args.threads)?;
        if args.shard.is_some() {
            say!(
                "rows in {}; `--report-only` with the same options rebuilds the table once every shard is done",
                setting.out.display()
            );
            return Ok(());
        }
    }
    let written = markdown::write(&setting)?;
    say!("wrote {}", written.display());
    Ok(())
}

/// A task, a set and a row, with the seeds of its units.
struct Group {
    task: Box<dyn Task>,
    set: String,
    entry: &'static Entry,
    seeds: Vec<u64>,
    pairs: TestSet,
}

impl Group {
    fn unit(&self, seed: u64) -> Unit {
        Unit {
            task: self.task.name().to_string(),
            set: self.set.clone(),
            entry: self.entry,
            seed,
        }
    }
}

/// Whether `stored` holds a row of `pair` with today's `key`.
fn current(stored: &[Row], pair: &str, key: &str) -> bool {
    stored.iter().any(|r| r.pair == pair && r.key == key)
}

/// Runs `units`: for each pair, its row if one holds today's key, else the episode (kept or
/// run), each unit's file rewritten after every episode.
fn run_units(setting: &Setting, units: &[Unit], threads: usize) -> Result<()> {
    // Units come grouped by task, set and row: each group loads its planner once.
    let mut groups: Vec<Group> = Vec::new();
    for unit in units {
        match groups.last_mut() {
            Some(g) if g.task.name() == unit.task && g.set == unit.set && g.entry == unit.entry => {
                if g.seeds.contains(&unit.seed) {
                    bail!("seed {} given twice", unit.seed);
                }
                g.seeds.push(unit.seed)
            }
            _ => {
                let task = task_by_name(&unit.task)?;
                let pairs = setting.pairs(task.as_ref(), &unit.set)?;
                groups.push(Group {
                    task,
                    set: unit.set.clone(),
                    entry: unit.entry,
                    seeds: vec![unit.seed],
                    pairs,
                });
            }
        }
    }
    let mut runners = groups
        .iter()
        .map(|g| setting.episodes(g.task.as_ref(), &g.set, g.entry, threads))
        .collect::<Result<Vec<_>>>()?;
    // The episodes without a current row, for the bar's length and ETA.
    let mut todo = 0;
    for (g, episodes) in groups.iter().zip(&runners) {
        for &seed in &g.seeds {
            let stored = rows::read(&g.unit(seed).path(&setting.out))?;
            let fresh = g
                .pairs
                .pairs
                .iter()
                .filter(|pair| !current(&stored, &pair.name, &episodes.key(pair, seed)))
                .count();
            todo += fresh * setting.steps(g.task.as_ref());
        }
    }
    let bar = steps_bar(todo as u64);
    for (g, episodes) in groups.iter().zip(&mut runners) {
        for &seed in &g.seeds {
            run_unit(setting, &g.unit(seed), &g.pairs, episodes, &bar)?;
        }
    }
    bar.finish_and_clear();
    Ok(())
}

/// Runs one unit's pairs, keeping rows of other pairs and rewriting its file after each.
fn run_unit(
    setting: &Setting,
    unit: &Unit,
    pairs: &TestSet,
    episodes: &mut Episodes,
    bar: &indicatif::ProgressBar,
) -> Result<()> {
    let path = unit.path(&setting.out);
    let mut stored = rows::read(&path)?;
    for pair in &pairs.pairs {
        let key = episodes.key(pair, unit.seed);
        if current(&stored, &pair.name, &key) {
            continue;
        }
        let slot = episodes.slot(pair, unit.seed);
        bar.set_message(format!(
            "{} {} {} seed {}",
            unit.task, unit.entry.name, pair.name, unit.seed
        ));
        let (record, kept) = episodes.get(slot, pair, unit.seed, bar)?;
        bar.suspend(|| {
            say!(
                "{} {}: {}",
                unit.task,
                unit.entry.name,
                episodes::line(&record, unit.seed, None, kept)
            )
        });
        let row = Row {
            pair: pair.name.clone(),
            min_distance_cm: record.min_distance_cm(),
            final_distance_cm: *record.distances_cm.last().unwrap_or(&f64::NAN),
            success: record.outcome.as_ref().map(|o| o.success()),
            diverged: record.diverged.is_some(),
            kernels: KernelLevel::detect(),
            key,
        };
        stored.retain(|r| r.pair != row.pair);
        stored.push(row);
        // In the set's order, rows of pairs no longer in it last.
        let order = |r: &Row| {
            pairs
                .pairs
                .iter()
                .position(|p| p.name == r.pair)
                .unwrap_or(usize::MAX)
        };
        stored.sort_by_key(order);
        rows::write(&path, &stored)?;
    }
    Ok(())
}
