//! `table.md` and one chart per test set (`table-<set>.png`), rebuilt from every row in the
//! rows' folder whose key is today's. Rows of another config, model or episode length are
//! counted as stale, rows of another kernel level apart; both are left out. Rows of pairs that
//! `--only` leaves out are neither.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result};
use plotters::prelude::*;
use subdiff_nn::KernelLevel;
use subdiff_tasks::task_by_name;

use super::Setting;
use super::entries::Entry;
use super::rows::{self, Unit};
use super::stats::{self, Grid, Interval, REPLICATES};
use crate::fonts::{self, SANS};
use crate::report::atomic_write;

/// The tasks in Table 1's column order.
const TASKS: [&str; 2] = ["rope", "notebook"];

/// One cell: a row on a task's set.
struct Cell {
    entry: &'static Entry,
    seeds: Vec<u64>,
    /// Per pair of the set, per seed: the score, if a current row holds it.
    scores: Vec<Vec<Option<f64>>>,
    successes: Vec<bool>,
    /// Episodes of current rows that a diverged simulation ended early.
    diverged: usize,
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
struct Shown {
    mean: f64,
    std: f64,
    interval: Option<Interval>,
    versus_ours: Option<Interval>,
    episodes: usize,
    expected: usize,
    pairs: usize,
    seeds: usize,
}

/// Rebuilds `table.md` (and the charts) in the rows' folder; returns its path.
pub fn write(setting: &Setting) -> Result<PathBuf> {
    let units = Unit::all(&setting.out)?;
    // (set, task) → method → its cell.
    let mut cells: BTreeMap<(String, String), Vec<Cell>> = BTreeMap::new();
    let level = KernelLevel::detect();
    // Stale rows: of another config, model or episode length; of another kernel level.
    let (mut stale, mut other_level) = (0, BTreeMap::<KernelLevel, usize>::new());
    for unit in &units {
        let task = task_by_name(&unit.task)?;
        let pairs = setting.pairs(task.as_ref(), &unit.set)?;
        let keeper = setting.keeper(task.as_ref(), &unit.set, unit.entry)?;
        let steps = setting.steps(task.as_ref());
        let stored = rows::read(&unit.path(&setting.out))?;
        let by_set = cells
            .entry((unit.set.clone(), unit.task.clone()))
            .or_default();
        let index = match by_set.iter().position(|c| c.entry == unit.entry) {
            Some(i) => i,
            None => {
                by_set.push(Cell {
                    entry: unit.entry,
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
            .map(|pair| keeper.key(pair, unit.seed, steps))
            .collect();
        for (p, (pair, key)) in pairs.pairs.iter().zip(&keys).enumerate() {
            let row = stored.iter().find(|r| r.pair == pair.name && r.key == *key);
            cell.scores[p].push(row.map(|r| r.min_distance_cm));
            cell.successes.extend(row.and_then(|r| r.success));
            cell.diverged += usize::from(row.is_some_and(|r| r.diverged));
        }
        // Rows of pairs that `--only` leaves out are neither shown nor stale.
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
    let mut text = String::from(HEAD);
    text += &format!(
        "\nEvery row shown was made with the matrix products on {level}: a row counts only on \
         the kernel level that made it (docs/reliability.md, \"What reproduces\").\n"
    );
    if cells.is_empty() {
        text += "\nNo rows yet.\n";
    }
    let mut sets: Vec<String> = cells.keys().map(|(set, _)| set.clone()).collect();
    sets.dedup();
    for set in &sets {
        let mut tasks: Vec<&String> = cells
            .keys()
            .filter(|(s, _)| s == set)
            .map(|(_, t)| t)
            .collect();
        tasks.sort_by_key(|t| TASKS.iter().position(|n| n == t).unwrap_or(usize::MAX));
        let mut shown: BTreeMap<(&str, &'static str), Shown> = BTreeMap::new();
        let mut methods: Vec<&'static Entry> = Vec::new();
        for task in &tasks {
            let by_method = &cells[&(set.clone(), (*task).clone())];
            for cell in by_method {
                if !methods.contains(&cell.entry) {
                    methods.push(cell.entry);
                }
            }
            for (cell, s) in by_method.iter().zip(show(by_method)) {
                shown.insert((task.as_str(), cell.entry.name), s);
            }
        }
        methods.sort_by_key(|e| e.order());
        text += &format!("\n## {}\n\n", set_title(set));
        text += "| method |";
        for task in &tasks {
            text += &format!(" {task}: mean ± std (cm) | 95% CI | − Ours, 95% CI | paper |");
        }
        text += "\n|---|";
        text += &"---|---|---|---|".repeat(tasks.len());
        text += "\n";
        for &entry in &methods {
            text += &format!("| {} |", entry.label);
            for task in &tasks {
                let paper = paper(entry, task, set);
                match shown.get(&(task.as_str(), entry.name)) {
                    Some(s) => text += &format!(" {} | {paper} |", cell_text(s)),
                    None => text += &format!(" — | | | {paper} |"),
                }
            }
            text += "\n";
        }
        text += "\n";
        for task in &tasks {
            let mut by_method: Vec<&Cell> = cells[&(set.clone(), (*task).clone())].iter().collect();
            by_method.sort_by_key(|c| c.entry.order());
            for cell in by_method {
                if !cell.successes.is_empty() {
                    let passed = cell.successes.iter().filter(|&&s| s).count();
                    text += &format!(
                        "- {task}, {}: task success in {passed} of {} episodes\n",
                        cell.entry.label,
                        cell.successes.len()
                    );
                }
                if cell.diverged > 0 {
                    text += &format!(
                        "- {task}, {}: the simulation diverged in {} episodes, each ended there \
                         and scored at its last stable state\n",
                        cell.entry.label, cell.diverged
                    );
                }
            }
        }
        let chart = setting.out.join(format!("table-{set}.png"));
        draw(&chart, set, &tasks, &methods, &shown)?;
        text += &format!("\n![{}](table-{set}.png)\n", set_title(set));
    }
    if stale > 0 {
        text += &format!(
            "\n{stale} rows are stale (another config, model or episode length) and left out: \
             `cargo xtask table` with the same options reruns them.\n"
        );
    }
    for (other, rows) in &other_level {
        text += &format!(
            "\n{rows} rows were made on {other}, not this machine's level, and are left out: \
             `cargo xtask table` with the same options makes this level's own.\n"
        );
    }
    let path = setting.out.join("table.md");
    std::fs::create_dir_all(&setting.out)?;
    atomic_write(&path, text.as_bytes())?;
    Ok(path)
}

const HEAD: &str = "# Table 1, reproduced

Rebuilt by `cargo xtask table` from the rows beside this file (`<task>/<set>/<method>/seed<s>.csv`,
one per pair). Each cell is the paper's number: per pair the minimum distance to the goal over
the episode (cm), averaged over the seeds, then the mean ± std over the pairs. Beside it, the
paired bootstrap 95% interval of that mean (2,000 resamples: the pairs with replacement, then
each drawn pair's seeds; the same draws for every method of a set, so that the interval of the
difference to Ours is paired), and the paper's Table 1 (its 10 authored pairs per task).
";

fn set_title(set: &str) -> String {
    if set == "authored" {
        "The authored pairs (`assets/testsets/<task>.toml`)".into()
    } else {
        format!("The `{set}` pairs (`assets/testsets/<task>-{set}.toml`)")
    }
}

fn paper(entry: &Entry, task: &str, set: &str) -> String {
    let column = TASKS.iter().position(|t| *t == task);
    match (entry.paper, column) {
        (Some(numbers), Some(c)) if set == "authored" => numbers[c].into(),
        _ => "—".into(),
    }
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
        .position(|(c, _)| c.entry.name == "subgoal-diffuser");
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

fn cell_text(s: &Shown) -> String {
    let interval =
        |i: Option<Interval>| i.map_or(String::new(), |i| format!("[{:.2}, {:.2}]", i.low, i.high));
    if s.episodes == 0 {
        return format!("— (0 of {} episodes current) | |", s.expected);
    }
    let size = if s.episodes == s.expected {
        format!("{} × {}", s.pairs, s.seeds)
    } else {
        format!("{} of {} episodes", s.episodes, s.expected)
    };
    format!(
        "{:.2} ± {:.2} ({size}) | {} | {}",
        s.mean,
        s.std,
        interval(s.interval),
        interval(s.versus_ours)
    )
}

/// One panel per task: a bar per method with its 95% interval.
fn draw(
    path: &std::path::Path,
    set: &str,
    tasks: &[&String],
    methods: &[&Entry],
    shown: &BTreeMap<(&str, &'static str), Shown>,
) -> Result<()> {
    fonts::register();
    // Wide enough for the title with one task.
    let size = ((40 + 340 * tasks.len() as u32).max(600), 400);
    // The encoder takes the format from the extension, which `write_with` keeps last.
    subdiff_files::write_with(path, |partial| -> Result<()> {
        let root = BitMapBackend::new(partial, size).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(
            &format!("{set} pairs: minimum distance to the goal (bars: mean; lines: 95% CI)"),
            (SANS, 15),
        )?;
        for (panel, task) in root.split_evenly((1, tasks.len())).iter().zip(tasks) {
            let cells: Vec<(usize, &Shown)> = methods
                .iter()
                .enumerate()
                .filter_map(|(m, entry)| Some((m, shown.get(&(task.as_str(), entry.name))?)))
                .filter(|(_, s)| s.episodes > 0)
                .collect();
            let top = cells
                .iter()
                .map(|(_, s)| s.interval.map_or(s.mean + s.std, |i| i.high))
                .fold(1.0, f64::max);
            // Room above the bars for the legend.
            let headroom = 1.2 + 0.12 * methods.len() as f64;
            let mut chart = ChartBuilder::on(panel)
                .caption(task.as_str(), (SANS, 14))
                .margin(10)
                .x_label_area_size(10)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..methods.len() as f64, 0.0..top * headroom)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .disable_x_axis()
                .y_desc("cm")
                .draw()?;
            for &(m, s) in &cells {
                let color = Palette99::pick(m).to_rgba();
                let x = m as f64 + 0.15;
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x, 0.0), (x + 0.7, s.mean)],
                        color.filled(),
                    )))?
                    .label(methods[m].label)
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 10, y + 5)], color.filled())
                    });
                if let Some(i) = s.interval {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(x + 0.35, i.low), (x + 0.35, i.high)],
                        BLACK.stroke_width(2),
                    )))?;
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font((SANS, 11))
                .draw()?;
        }
        root.present()?;
        Ok(())
    })
    .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shown(episodes: usize) -> Shown {
        Shown {
            mean: 2.5,
            std: 0.5,
            interval: None,
            versus_ours: None,
            episodes,
            expected: 50,
            pairs: 50,
            seeds: 1,
        }
    }

    fn cell(name: &str, scores: Vec<Vec<Option<f64>>>) -> Cell {
        Cell {
            entry: Entry::by_name(name).unwrap(),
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
    fn a_cell_says_how_many_of_its_episodes_are_current() {
        assert_eq!(cell_text(&shown(50)), "2.50 ± 0.50 (50 × 1) |  | ");
        assert_eq!(cell_text(&shown(7)), "2.50 ± 0.50 (7 of 50 episodes) |  | ");
        // No current episode: no number, where the mean of nothing once read -0.00 ± -0.00.
        assert_eq!(cell_text(&shown(0)), "— (0 of 50 episodes current) | |");
    }
}
