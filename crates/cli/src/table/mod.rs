//! `subdiff table`: the paper's Table 1 as one command. Runs methods × tasks × test sets ×
//! seeds (or one shard of them), keeps each episode's row in small CSV files ([`rows`]),
//! then rebuilds `table.md` and the charts from every row there is ([`markdown`]). A pair
//! whose row holds today's key (the kept episodes' key: method, config, models, pair, seed,
//! length) is not run again, so the table accumulates across runs, shards and machines.

mod markdown;
mod rows;
mod stats;

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use subdiff_planner::Method;
use subdiff_tasks::{Task, TestSet, task_by_name};

use crate::episodes::{self, Episodes};
use crate::eval::{planner_config, shipped_models, steps_bar};
use crate::kept::Keeper;
use crate::runs::runs;
use rows::{Row, Unit};

/// The methods of Table 1 there are, in its order (the default of `--methods`).
pub const TABLE_METHODS: [Method; 2] = [Method::SubgoalDiffuser, Method::Mppi];

/// Options of `subdiff table`.
#[derive(clap::Args)]
pub struct TableArgs {
    /// Methods (comma-separated; default: Table 1's rows that exist, subgoal-diffuser and
    /// mppi).
    #[arg(long, value_delimiter = ',')]
    methods: Vec<Method>,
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
    /// Run only shard I of N (I from 0): every N-th unit of work (a task, set, method and
    /// seed), starting at the I-th. Shards write separate row files and leave the table to
    /// `--report-only` (with the same options), which rebuilds it from all the rows there are.
    #[arg(long, value_parser = parse_shard)]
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
    /// The planner config (default: assets/configs/planner.toml).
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

/// Parses `I/N`.
fn parse_shard(text: &str) -> Result<(usize, usize), String> {
    let parsed = text
        .split_once('/')
        .and_then(|(i, n)| Some((i.parse().ok()?, n.parse().ok()?)));
    match parsed {
        Some((i, n)) if i < n => Ok((i, n)),
        _ => Err(format!("`{text}`: expected I/N with 0 ≤ I < N, e.g. 0/4")),
    }
}

/// What the run and the report share: where rows are, how long episodes are, the config.
struct Setting {
    out: PathBuf,
    steps: Option<usize>,
    config: subdiff_planner::PlannerConfig,
    /// Only the first pair of each set.
    first_pair: bool,
    /// Only the pairs with these names (none: every pair).
    only: Vec<String>,
}

impl Setting {
    fn steps(&self, task: &dyn Task) -> usize {
        self.steps.unwrap_or(task.episode_limit())
    }

    /// The pairs of `set` on `task`.
    fn pairs(&self, task: &dyn Task, set: &str) -> Result<TestSet> {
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

    /// The keeper of a method's episodes on a task and set (the shipped models), in
    /// runs/table/<task>-<set>-<method>.
    fn keeper(&self, task: &dyn Task, set: &str, method: Method) -> Result<Keeper> {
        let kept = runs(&format!(
            "table/{}-{set}-{}/episodes",
            task.name(),
            method.name()
        ));
        Keeper::new(
            &kept,
            task,
            method,
            &self.config,
            &shipped_models(task.name()),
        )
    }

    /// A method's episodes on a task and set.
    fn episodes<'a>(
        &self,
        task: &'a dyn Task,
        set: &str,
        method: Method,
        threads: usize,
    ) -> Result<Episodes<'a>> {
        let keeper = self.keeper(task, set, method)?;
        let models = shipped_models(task.name());
        Episodes::new(
            task,
            method,
            &self.config,
            &models,
            threads,
            keeper,
            self.steps(task),
        )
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
        config: planner_config(args.config.as_deref())?,
        first_pair: quick,
        only: args.only.clone(),
    };
    if !args.report_only {
        let methods = if args.methods.is_empty() {
            TABLE_METHODS.to_vec()
        } else {
            args.methods.clone()
        };
        let seeds = if quick { vec![0] } else { args.seeds.clone() };
        anyhow::ensure!(!seeds.is_empty(), "--seeds needs at least one seed");
        let mut units = Vec::new();
        for task in &args.tasks {
            for set in &args.sets {
                for &method in &methods {
                    units.extend(seeds.iter().map(|&seed| Unit {
                        task: task.clone(),
                        set: set.clone(),
                        method,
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

/// A task, a set and a method, with the seeds of its units.
struct Group {
    task: Box<dyn Task>,
    set: String,
    method: Method,
    seeds: Vec<u64>,
    pairs: TestSet,
}

impl Group {
    fn unit(&self, seed: u64) -> Unit {
        Unit {
            task: self.task.name().to_string(),
            set: self.set.clone(),
            method: self.method,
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
    // Units come grouped by task, set and method: each group loads its planner once.
    let mut groups: Vec<Group> = Vec::new();
    for unit in units {
        match groups.last_mut() {
            Some(g)
                if g.task.name() == unit.task && g.set == unit.set && g.method == unit.method =>
            {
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
                    method: unit.method,
                    seeds: vec![unit.seed],
                    pairs,
                });
            }
        }
    }
    let mut runners = groups
        .iter()
        .map(|g| setting.episodes(g.task.as_ref(), &g.set, g.method, threads))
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
                .filter(|pair| !current(&stored, &pair.name, episodes.slot(pair, seed).key()))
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
        let slot = episodes.slot(pair, unit.seed);
        let key = slot.key().to_string();
        if current(&stored, &pair.name, &key) {
            continue;
        }
        bar.set_message(format!(
            "{} {} {} seed {}",
            unit.task,
            unit.method.name(),
            pair.name,
            unit.seed
        ));
        let (record, kept) = episodes.get(slot, pair, unit.seed, bar)?;
        bar.suspend(|| {
            say!(
                "{} {}: {}",
                unit.task,
                unit.method.name(),
                episodes::line(&record, unit.seed, None, kept)
            )
        });
        let row = Row {
            pair: pair.name.clone(),
            min_distance_cm: record.min_distance_cm(),
            final_distance_cm: *record.distances_cm.last().unwrap_or(&f64::NAN),
            success: record.outcome.as_ref().map(|o| o.success()),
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
