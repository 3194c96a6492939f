//! Table 1 as a run: methods × tasks × test sets × seeds in units of work ([`Unit`]), each
//! episode's row kept in small CSV files ([`rows`](crate::rows)), and the table's cells
//! computed from every current row there is ([`summary`]). A pair whose row holds today's
//! key (the episode store's key) is not run again, so the table accumulates across runs,
//! shards and machines.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use subdiff_files::Lock;
use subdiff_nn::KernelLevel;
use subdiff_tasks::{EpisodeRecord, Task, TestSet, task_by_name};

use crate::episodes::Episodes;
use crate::rows::{self, Row, Unit};
use crate::stats::{self, Grid, Interval, REPLICATES};
use crate::store::Store;
use crate::variant::{VARIANTS, Variant};

/// The tasks in Table 1's column order.
pub const TASKS: [&str; 2] = ["rope", "notebook"];

/// What a run and its report share: where rows are, how long episodes are, the config.
pub struct Setting {
    /// The rows' folder (where table.md goes too).
    pub out: PathBuf,
    /// Control steps an episode (none: each task's limit).
    pub steps: Option<usize>,
    /// The base planner config's file, if one was given for every task.
    pub config: Option<PathBuf>,
    /// Only the first pair of each set.
    pub first_pair: bool,
    /// Only the pairs with these names (none: every pair).
    pub only: Vec<String>,
    /// Where each row's kept episodes are: `<episodes>/<task>-<set>-<row>/episodes`.
    pub episodes: PathBuf,
}

impl Setting {
    /// Control steps an episode on `task`.
    pub fn steps(&self, task: &dyn Task) -> usize {
        self.steps.unwrap_or(task.episode_limit())
    }

    /// The files of the planner config `variant`'s row on `task` starts from.
    fn base(&self, task: &dyn Task, variant: &Variant) -> Vec<PathBuf> {
        match &self.config {
            Some(config) => vec![config.clone()],
            None => subdiff_planner::chosen_config_files(task.name(), variant.method),
        }
    }

    /// The pairs of `set` on `task`.
    pub fn pairs(&self, task: &dyn Task, set: &str) -> Result<TestSet> {
        let mut pairs = read_pairs(task, Some(&set_path(task, set)?), &self.only)?;
        if self.first_pair {
            pairs.pairs.truncate(1);
        }
        Ok(pairs)
    }

    /// The store of a row's episodes on a task and set (its models).
    pub fn store(&self, task: &dyn Task, set: &str, variant: &Variant) -> Result<Store> {
        let kept = self
            .episodes
            .join(format!("{}-{set}-{}", task.name(), variant.name))
            .join("episodes");
        let config = variant.config(&self.base(task, variant))?;
        Store::new(
            &kept,
            task,
            variant.method,
            &config,
            &variant.models(task.name()),
        )
    }

    /// A row's episodes on a task and set.
    pub fn episodes<'a>(
        &self,
        task: &'a dyn Task,
        set: &str,
        variant: &Variant,
        threads: usize,
    ) -> Result<Episodes<'a>> {
        let store = self.store(task, set, variant)?;
        let config = variant.config(&self.base(task, variant))?;
        let models = variant.models(task.name());
        let steps = self.steps(task);
        Episodes::new(
            task,
            variant.method,
            &config,
            &models,
            threads,
            store,
            steps,
        )
    }
}

/// The file of the test set `set` of `task`: `authored` is the task's own
/// (`assets/testsets/<task>.toml`), any other `assets/testsets/<task>-<set>.toml`.
pub fn set_path(task: &dyn Task, set: &str) -> Result<PathBuf> {
    let named = !set.is_empty()
        && set
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
    if !named {
        bail!("test set `{set}`: a set is `authored` or a file suffix of a-z, 0-9 and -");
    }
    Ok(if set == "authored" {
        task.test_set_path()
    } else {
        subdiff_tasks::assets_dir()
            .join("testsets")
            .join(format!("{}-{set}.toml", task.name()))
    })
}

/// A task's test set (from `pairs`, or the task's own), kept to the pairs named in `only`
/// when it names any.
pub fn read_pairs(task: &dyn Task, pairs: Option<&Path>, only: &[String]) -> Result<TestSet> {
    let path = pairs.map_or_else(|| task.test_set_path(), Path::to_path_buf);
    let mut set = TestSet::read(&path, task)?;
    if !only.is_empty() {
        set.pairs.retain(|p| only.contains(&p.name));
        if set.pairs.is_empty() {
            bail!("no pair of {} is named {only:?}", path.display());
        }
    }
    Ok(set)
}

/// The units of `variants` (none: Table 1's rows whose models are shipped for each task) on
/// `tasks` × `sets` × `seeds`, grouped by task, set and row; with `shard` (I of N), every N-th
/// from the I-th.
pub fn units(
    tasks: &[String],
    sets: &[String],
    variants: &[&'static Variant],
    seeds: &[u64],
    shard: Option<(usize, usize)>,
) -> Vec<Unit> {
    let mut units = Vec::new();
    for task in tasks {
        for set in sets {
            let chosen: Vec<&'static Variant> = if variants.is_empty() {
                VARIANTS.iter().filter(|v| v.by_default(task)).collect()
            } else {
                variants.to_vec()
            };
            for &variant in &chosen {
                units.extend(seeds.iter().map(|&seed| Unit {
                    task: task.clone(),
                    set: set.clone(),
                    variant,
                    seed,
                }));
            }
        }
    }
    match shard {
        Some((i, n)) => units.into_iter().skip(i).step_by(n).collect(),
        None => units,
    }
}

/// What a run of the table tells as it goes (the command line draws a bar over its control
/// steps and prints a line an episode).
pub trait Progress {
    /// The run will take `steps` control steps (the episodes without a current row).
    fn start(&mut self, steps: u64);
    /// `position` steps of the run are done; `message` says which episode runs.
    fn advance(&mut self, position: u64, message: &str);
    /// An episode of `unit` ended: run now, or taken from the store (`kept`).
    fn episode(&mut self, unit: &Unit, record: &EpisodeRecord, kept: bool);
}

/// A task, a set and a row, with the seeds of its units.
struct Group {
    task: Box<dyn Task>,
    set: String,
    variant: &'static Variant,
    seeds: Vec<u64>,
    pairs: TestSet,
}

impl Group {
    fn unit(&self, seed: u64) -> Unit {
        Unit {
            task: self.task.name().to_string(),
            set: self.set.clone(),
            variant: self.variant,
            seed,
        }
    }
}

/// Whether `stored` holds a row of `pair` with today's `key`.
fn current(stored: &[Row], pair: &str, key: &str) -> bool {
    stored.iter().any(|r| r.pair == pair && r.key == key)
}

/// Runs `units` (`threads` rollout workers): for each pair, its row if one holds today's key,
/// else the episode (kept or run), each unit's file rewritten after every episode.
pub fn run(
    setting: &Setting,
    units: &[Unit],
    threads: usize,
    progress: &mut dyn Progress,
) -> Result<()> {
    // Units come grouped by task, set and row: each group loads its planner once.
    let mut groups: Vec<Group> = Vec::new();
    for unit in units {
        match groups.last_mut() {
            Some(g)
                if g.task.name() == unit.task && g.set == unit.set && g.variant == unit.variant =>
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
                    variant: unit.variant,
                    seeds: vec![unit.seed],
                    pairs,
                });
            }
        }
    }
    let mut runners = groups
        .iter()
        .map(|g| setting.episodes(g.task.as_ref(), &g.set, g.variant, threads))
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
            todo += fresh * episodes.steps();
        }
    }
    progress.start(todo as u64);
    let mut position = 0;
    // A unit that another process runs (on the same folder) waits until the free ones are done.
    let mut waiting = Vec::new();
    for (i, g) in groups.iter().enumerate() {
        for &seed in &g.seeds {
            let unit = g.unit(seed);
            match unit.lock(&setting.out, false)? {
                Some(_lock) => {
                    let episodes = &mut runners[i];
                    run_unit(setting, &unit, &g.pairs, episodes, progress, &mut position)?
                }
                None => waiting.push((i, unit)),
            }
        }
    }
    for (i, unit) in waiting {
        let what = format!(
            "waiting for another process on {}",
            unit.path(&setting.out).display()
        );
        progress.advance(position, &what);
        let _lock = unit.lock(&setting.out, true)?;
        let episodes = &mut runners[i];
        run_unit(
            setting,
            &unit,
            &groups[i].pairs,
            episodes,
            progress,
            &mut position,
        )?;
    }
    Ok(())
}

/// Holds the report of the rows' folder `out` (`report.lock` there) while one process reads
/// its rows and writes `table.md`, so that the last to write has read every row.
pub fn report_lock(out: &Path) -> Result<Lock> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let path = out.join("report.lock");
    Lock::take(&path).with_context(|| format!("locking {}", path.display()))
}

/// Runs one unit's pairs (its lock held), keeping rows of other pairs and rewriting its file
/// after each.
fn run_unit(
    setting: &Setting,
    unit: &Unit,
    pairs: &TestSet,
    episodes: &mut Episodes,
    progress: &mut dyn Progress,
    position: &mut u64,
) -> Result<()> {
    let path = unit.path(&setting.out);
    let mut stored = rows::read(&path)?;
    for pair in &pairs.pairs {
        let key = episodes.key(pair, unit.seed);
        if current(&stored, &pair.name, &key) {
            continue;
        }
        let slot = episodes.slot(pair, unit.seed);
        let what = format!(
            "{} {} {} seed {}",
            unit.task, unit.variant.name, pair.name, unit.seed
        );
        progress.advance(*position, &what);
        let before = *position;
        let mut step_done = |done: usize, distance: f64| {
            let message = format!("{} seed {}, {distance:.1} cm", pair.name, unit.seed);
            progress.advance(before + done as u64, &message);
        };
        let (record, kept) = episodes.get(slot, pair, unit.seed, &mut step_done)?;
        *position = before + episodes.steps() as u64;
        progress.advance(*position, &what);
        progress.episode(unit, &record, kept);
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

/// One cell: a row on a task's set.
pub struct Cell {
    /// The row.
    pub variant: &'static Variant,
    /// The seeds of its units.
    pub seeds: Vec<u64>,
    /// Per pair of the set, per seed: the score, if a current row holds it.
    pub scores: Vec<Vec<Option<f64>>>,
    /// The task's success checks of its current rows that have them.
    pub successes: Vec<bool>,
    /// Episodes of current rows that a diverged simulation ended early.
    pub diverged: usize,
}

impl Cell {
    /// The full grid, if every pair has every seed.
    fn grid(&self) -> Option<Grid> {
        self.scores
            .iter()
            .map(|seeds| seeds.iter().copied().collect::<Option<Vec<f64>>>())
            .collect()
    }

    fn present(&self) -> Vec<f64> {
        self.scores.iter().flatten().flatten().copied().collect()
    }

    fn expected(&self) -> usize {
        self.scores.len() * self.seeds.len()
    }
}

/// What the table shows of one cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Shown {
    /// Table 1's mean (over pairs of the mean over seeds; over the present scores if some
    /// are missing).
    pub mean: f64,
    /// Its standard deviation over pairs.
    pub std: f64,
    /// The bootstrap 95% interval of the mean, for a complete cell.
    pub interval: Option<Interval>,
    /// The paired interval of this row's mean minus Ours', for a complete cell beside a
    /// complete Ours.
    pub versus_ours: Option<Interval>,
    /// Its current episodes.
    pub episodes: usize,
    /// The episodes it would have complete.
    pub expected: usize,
    /// The set's pairs.
    pub pairs: usize,
    /// Its seeds.
    pub seeds: usize,
}

/// The cells of one task's set, with what each shows.
pub struct TaskCells {
    /// The task.
    pub task: String,
    /// Its cells, in the order their rows' folders are found.
    pub cells: Vec<Cell>,
    /// What each cell shows.
    pub shown: Vec<Shown>,
}

/// The table of one test set.
pub struct SetCells {
    /// The set.
    pub set: String,
    /// Its tasks, in Table 1's column order.
    pub tasks: Vec<TaskCells>,
}

/// Every current row under the setting's folder, as the table's cells.
pub struct Summary {
    /// The kernel level the rows are current on.
    pub level: KernelLevel,
    /// The sets, by name.
    pub sets: Vec<SetCells>,
    /// Rows of another config, model or episode length, on `level`.
    pub stale: usize,
    /// Rows made on other levels, by level.
    pub other_level: BTreeMap<KernelLevel, usize>,
}

/// The table from every row under `setting.out` whose key is today's on `level` (this
/// machine's, or another's whose rows are read here). Rows of another config, model or
/// episode length count as stale, rows of another level apart; both are left out. Rows of
/// pairs that `only` leaves out are neither.
pub fn summary(setting: &Setting, level: KernelLevel) -> Result<Summary> {
    let units = Unit::all(&setting.out)?;
    // (set, task) → its cells.
    let mut cells: BTreeMap<(String, String), Vec<Cell>> = BTreeMap::new();
    let (mut stale, mut other_level) = (0, BTreeMap::<KernelLevel, usize>::new());
    for unit in &units {
        let task = task_by_name(&unit.task)?;
        let pairs = setting.pairs(task.as_ref(), &unit.set)?;
        let store = setting
            .store(task.as_ref(), &unit.set, unit.variant)?
            .at_level(level);
        let steps = setting.steps(task.as_ref());
        let stored = rows::read(&unit.path(&setting.out))?;
        let by_set = cells
            .entry((unit.set.clone(), unit.task.clone()))
            .or_default();
        let index = match by_set.iter().position(|c| c.variant == unit.variant) {
            Some(i) => i,
            None => {
                by_set.push(Cell {
                    variant: unit.variant,
                    seeds: Vec::new(),
                    scores: vec![Vec::new(); pairs.pairs.len()],
                    successes: Vec::new(),
                    diverged: 0,
                });
                by_set.len() - 1
            }
        };
        let cell = &mut by_set[index];
        cell.seeds.push(unit.seed);
        let keys: Vec<String> = pairs
            .pairs
            .iter()
            .map(|pair| store.key(pair, unit.seed, steps))
            .collect();
        for (p, (pair, key)) in pairs.pairs.iter().zip(&keys).enumerate() {
            let row = stored.iter().find(|r| r.pair == pair.name && r.key == *key);
            cell.scores[p].push(row.map(|r| r.min_distance_cm));
            cell.successes.extend(row.and_then(|r| r.success));
            cell.diverged += usize::from(row.is_some_and(|r| r.diverged));
        }
        // Rows of pairs that `only` leaves out are neither shown nor stale.
        for row in stored.iter().filter(|r| {
            let pair = pairs.pairs.iter().position(|pair| pair.name == r.pair);
            pair.is_some_and(|p| keys[p] != r.key)
        }) {
            match row.kernels == level {
                true => stale += 1,
                false => *other_level.entry(row.kernels).or_default() += 1,
            }
        }
    }
    let mut sets: Vec<SetCells> = Vec::new();
    for ((set, task), cells) in cells {
        if sets.last().is_none_or(|s| s.set != set) {
            sets.push(SetCells {
                set: set.clone(),
                tasks: Vec::new(),
            });
        }
        let shown = show(&cells);
        let tasks = &mut sets.last_mut().expect("pushed").tasks;
        tasks.push(TaskCells { task, cells, shown });
        tasks.sort_by_key(|t| {
            TASKS
                .iter()
                .position(|n| *n == t.task)
                .unwrap_or(usize::MAX)
        });
    }
    Ok(Summary {
        level,
        sets,
        stale,
        other_level,
    })
}

/// The shown statistics of every cell of one task's set (intervals for the complete ones,
/// paired among them).
fn show(cells: &[Cell]) -> Vec<Shown> {
    let grids: Vec<Option<Grid>> = cells.iter().map(Cell::grid).collect();
    let complete: Vec<&Grid> = grids.iter().flatten().collect();
    let means = stats::replicates(&complete, REPLICATES);
    let ours = cells
        .iter()
        .zip(&grids)
        .filter(|(_, g)| g.is_some())
        .position(|(c, _)| c.variant.name == "subgoal-diffuser");
    let mut next = 0;
    cells
        .iter()
        .zip(&grids)
        .map(|(cell, grid)| {
            let (mean, std, interval, versus_ours) = match grid {
                Some(grid) => {
                    let (mean, std) = stats::cell(grid);
                    let mine = &means[next];
                    let versus = ours
                        .filter(|&o| o != next)
                        .map(|o| stats::difference(mine, &means[o]));
                    next += 1;
                    (mean, std, Some(stats::interval(mine)), versus)
                }
                None => {
                    let (mean, std) = subdiff_tasks::metric::mean_std(&cell.present());
                    (mean, std, None, None)
                }
            };
            Shown {
                mean,
                std,
                interval,
                versus_ours,
                episodes: cell.present().len(),
                expected: cell.expected(),
                pairs: cell.scores.len(),
                seeds: cell.seeds.len(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(name: &str, scores: Vec<Vec<Option<f64>>>) -> Cell {
        Cell {
            variant: Variant::by_name(name).unwrap(),
            seeds: vec![0],
            scores,
            successes: Vec::new(),
            diverged: 0,
        }
    }

    #[test]
    fn the_paired_intervals_are_against_ours_among_the_complete_cells() {
        let full = |offset: f64| -> Vec<Vec<Option<f64>>> {
            (0..6).map(|p| vec![Some(p as f64 + offset)]).collect()
        };
        // An incomplete row first: Ours is the second cell but the first complete one.
        let mut partial = full(9.0);
        partial[2] = vec![None];
        let cells = [
            cell("mppi", partial),
            cell("subgoal-diffuser", full(0.0)),
            cell("diffusion-policy", full(3.0)),
        ];
        let shown = show(&cells);
        assert!(
            shown[0].versus_ours.is_none(),
            "an incomplete row has no interval"
        );
        assert_eq!((shown[0].episodes, shown[0].expected), (5, 6));
        assert!(
            shown[1].versus_ours.is_none(),
            "Ours is not compared with itself"
        );
        // Every pair 3 cm behind Ours: every paired draw differs by 3.
        let versus = shown[2]
            .versus_ours
            .expect("a complete row is compared with Ours");
        assert!((versus.low - 3.0).abs() < 1e-9 && (versus.high - 3.0).abs() < 1e-9);
    }

    #[test]
    fn units_group_by_task_set_and_row_and_shards_split_them() {
        let mppi = Variant::by_name("mppi").unwrap();
        let ours = Variant::by_name("subgoal-diffuser").unwrap();
        let all = units(
            &["rope".into()],
            &["authored".into(), "50".into()],
            &[mppi, ours],
            &[0, 1],
            None,
        );
        assert_eq!(all.len(), 8);
        assert_eq!(
            (all[0].variant, all[1].variant, all[2].variant),
            (mppi, mppi, ours)
        );
        assert_eq!((all[1].seed, all[4].set.as_str()), (1, "50"));
        let shard = units(
            &["rope".into()],
            &["authored".into(), "50".into()],
            &[mppi, ours],
            &[0, 1],
            Some((1, 3)),
        );
        assert_eq!(shard, [all[1].clone(), all[4].clone(), all[7].clone()]);
    }
}
