//! `table.md` and one chart per test set (`table-<set>.png`), written from the table's cells
//! ([`subdiff_experiment::table::summary`]: every current row in the rows' folder). Rows of
//! another config, model or episode length are counted as stale, rows of another kernel level
//! apart; both are left out.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result};
use plotters::prelude::*;
use subdiff_experiment::Variant;
use subdiff_experiment::stats::Interval;
use subdiff_experiment::table::{Setting, Shown, TASKS, report_lock, summary};
use subdiff_nn::KernelLevel;

use crate::style::{self, SANS};
use crate::write_file;

/// Rebuilds `table.md` (and the charts) in the rows' folder from the rows current on `level`
/// (this machine's, or the level of rows made elsewhere); returns its path.
pub fn write(setting: &Setting, level: KernelLevel) -> Result<PathBuf> {
    let _report = report_lock(&setting.out)?;
    let summary = summary(setting, level)?;
    let mut text = String::from(HEAD);
    text += &format!(
        "\nEvery row shown is current with the matrix products on {level}: a row counts only on \
         the kernel level that made it, but x86-64-v3 and v4 share the rows of the methods that \
         run no network (docs/reliability.md, \"What reproduces\").\n"
    );
    if level == KernelLevel::X86V4 {
        text += "\nx86-64-v4 is the opt-in level (gemm's AVX-512 kernels): a default build runs \
                 x86-64-v3 on every x86-64 CPU, so it reruns none of the network rows shown; \
                 `cargo xtask table --kernels x86-64-v4` on a CPU with AVX-512 does.\n";
    }
    if summary.sets.is_empty() {
        text += "\nNo rows yet.\n";
    }
    for set_cells in &summary.sets {
        let set = &set_cells.set;
        let tasks: Vec<&String> = set_cells.tasks.iter().map(|t| &t.task).collect();
        let mut shown: BTreeMap<(&str, &'static str), Shown> = BTreeMap::new();
        let mut methods: Vec<&'static Variant> = Vec::new();
        for task in &set_cells.tasks {
            for (cell, s) in task.cells.iter().zip(&task.shown) {
                if !methods.contains(&cell.variant) {
                    methods.push(cell.variant);
                }
                shown.insert((task.task.as_str(), cell.variant.name), s.clone());
            }
        }
        methods.sort_by_key(|v| v.order());
        text += &format!("\n## {}\n\n", set_title(set));
        text += "| method |";
        for task in &tasks {
            text += &format!(" {task}: mean ± std (cm) | 95% CI | − Ours, 95% CI | paper |");
        }
        text += "\n|---|";
        text += &"---|---|---|---|".repeat(tasks.len());
        text += "\n";
        for &variant in &methods {
            text += &format!("| {} |", variant.label);
            for task in &tasks {
                let paper = paper(variant, task, set);
                match shown.get(&(task.as_str(), variant.name)) {
                    Some(s) => text += &format!(" {} | {paper} |", cell_text(s)),
                    None => text += &format!(" — | | | {paper} |"),
                }
            }
            text += "\n";
        }
        text += "\n";
        for task in &set_cells.tasks {
            let mut by_method: Vec<_> = task.cells.iter().collect();
            by_method.sort_by_key(|c| c.variant.order());
            for cell in by_method {
                if !cell.successes.is_empty() {
                    let passed = cell.successes.iter().filter(|&&s| s).count();
                    text += &format!(
                        "- {}, {}: task success in {passed} of {} episodes\n",
                        task.task,
                        cell.variant.label,
                        cell.successes.len()
                    );
                }
                if cell.diverged > 0 {
                    text += &format!(
                        "- {}, {}: the simulation diverged in {} episodes, each ended there \
                         and scored at its last stable state\n",
                        task.task, cell.variant.label, cell.diverged
                    );
                }
            }
        }
        let chart = setting.out.join(format!("table-{set}.png"));
        draw(&chart, set, &tasks, &methods, &shown)?;
        text += &format!("\n![{}](table-{set}.png)\n", set_title(set));
    }
    if summary.stale > 0 {
        let stale = summary.stale;
        text += &format!(
            "\n{stale} rows are stale (another config, model or episode length) and left out: \
             `cargo xtask table` with the same options reruns them.\n"
        );
    }
    for (other, rows) in &summary.other_level {
        text += &format!(
            "\n{rows} rows were made on {other}, not the level shown, and are left out: \
             `cargo xtask table` with the same options makes this level's own.\n"
        );
    }
    let path = setting.out.join("table.md");
    std::fs::create_dir_all(&setting.out)?;
    write_file(&path, text.as_bytes())?;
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

fn paper(variant: &Variant, task: &str, set: &str) -> String {
    let column = TASKS.iter().position(|t| *t == task);
    match (variant.paper, column) {
        (Some(numbers), Some(c)) if set == "authored" => numbers[c].into(),
        _ => "—".into(),
    }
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
    methods: &[&Variant],
    shown: &BTreeMap<(&str, &'static str), Shown>,
) -> Result<()> {
    style::register();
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
                .filter_map(|(m, variant)| Some((m, shown.get(&(task.as_str(), variant.name))?)))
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
            style::legend(&mut chart, 11, SeriesLabelPosition::UpperRight)?;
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

    #[test]
    fn a_cell_says_how_many_of_its_episodes_are_current() {
        assert_eq!(cell_text(&shown(50)), "2.50 ± 0.50 (50 × 1) |  | ");
        assert_eq!(cell_text(&shown(7)), "2.50 ± 0.50 (7 of 50 episodes) |  | ");
        // No current episode: no number, where the mean of nothing once read -0.00 ± -0.00.
        assert_eq!(cell_text(&shown(0)), "— (0 of 50 episodes current) | |");
    }
}
