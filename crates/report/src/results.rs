//! Evaluation outputs: `results.json` (per pair and summary), `distances.csv` (distance
//! against step, one column per pair) and `plot.svg` (those curves, and the final keypoints
//! against the goal seen from above).

use std::path::Path;

use anyhow::Result;
use plotters::prelude::*;
use serde::Serialize;
use subdiff_nn::KernelLevel;
use subdiff_tasks::metric::mean_std;
use subdiff_tasks::{EpisodeRecord, ObstacleMeasures};

use crate::style::{self, SANS};
use crate::write_file;

#[derive(Serialize)]
struct CheckResult<'a> {
    name: &'a str,
    value: f64,
    passed: bool,
}

#[derive(Serialize)]
struct PairResult<'a> {
    name: &'a str,
    /// The task's success checks (the notebook's), if it has any.
    success: Option<bool>,
    checks: Vec<CheckResult<'a>>,
    /// The mean over seeds of the episode's minimum distance to the goal.
    min_distance_cm: f64,
    /// The minimum distance of each seed's episode, in the order of `seeds`.
    per_seed_cm: Vec<f64>,
    final_distance_cm: f64,
    planning_seconds: f64,
    final_keypoints: &'a [f64],
    goal: &'a [f64],
    /// Against the obstacles alone, each seed's episode (empty without obstacles).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    obstacles: Vec<ObstacleMeasures>,
}

#[derive(Serialize)]
struct Results<'a> {
    task: &'a str,
    method: &'a str,
    /// The SIMD level of the matrix products that made the episodes: results reproduce bit
    /// for bit on one level (docs/reliability.md).
    kernels: KernelLevel,
    /// Mean and std over the pairs of their per-pair mean over seeds (Table 1's numbers).
    mean_cm: f64,
    std_cm: f64,
    /// The seeds (added to each pair's own seed).
    seeds: &'a [u64],
    /// For each seed, the mean over pairs.
    per_seed_mean_cm: Vec<f64>,
    /// Against the obstacles alone, over every episode (absent without obstacles).
    #[serde(skip_serializing_if = "Option::is_none")]
    obstacles: Option<ObstacleSummary>,
    pairs: Vec<PairResult<'a>>,
}

/// An evaluation's episodes against their obstacles alone (not the floor or the table).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObstacleSummary {
    /// Episodes whose gripper entered an obstacle.
    pub gripper_inside: usize,
    /// Episodes measured.
    pub episodes: usize,
    /// The gripper's smallest clearance to an obstacle over the episodes, metres.
    pub smallest_clearance: f64,
    /// Generated subgoal keypoints inside an obstacle, over the episodes.
    pub subgoal_keypoints_inside: usize,
    /// Generated subgoal keypoints, over the episodes.
    pub subgoal_keypoints: usize,
}

impl ObstacleSummary {
    /// The summary of the episodes that have measures; `None` if none has.
    pub fn of(measures: &[Option<ObstacleMeasures>]) -> Option<Self> {
        let measured: Vec<&ObstacleMeasures> = measures.iter().flatten().collect();
        (!measured.is_empty()).then(|| Self {
            gripper_inside: measured
                .iter()
                .filter(|m| m.gripper_clearance < 0.0)
                .count(),
            episodes: measured.len(),
            smallest_clearance: measured
                .iter()
                .map(|m| m.gripper_clearance)
                .fold(f64::INFINITY, f64::min),
            subgoal_keypoints_inside: measured.iter().map(|m| m.subgoal_keypoints_inside).sum(),
            subgoal_keypoints: measured.iter().map(|m| m.subgoal_keypoints).sum(),
        })
    }
}

impl std::fmt::Display for ObstacleSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "against the obstacles alone: the gripper entered one in {} of {} episodes \
             (smallest clearance {:.2} cm); subgoal keypoints inside one: {} of {}",
            self.gripper_inside,
            self.episodes,
            100.0 * self.smallest_clearance,
            self.subgoal_keypoints_inside,
            self.subgoal_keypoints
        )?;
        if self.subgoal_keypoints > 0 {
            let share = self.subgoal_keypoints_inside as f64 / self.subgoal_keypoints as f64;
            write!(f, " ({:.2}%)", 100.0 * share)?;
        }
        Ok(())
    }
}

/// How many episodes each seed has in an evaluation's records, which eval orders seed by seed
/// (every pair of the first seed, then of the next).
pub(crate) fn pairs_per_seed(episodes: usize, seeds: usize) -> usize {
    (episodes / seeds.max(1)).max(1)
}

/// Writes the three files into `out` (created if needed), each atomically. `records` holds,
/// for each seed of `seeds` in turn, one episode per pair (in the same pair order), and
/// `obstacles` each one's measures against its obstacles (or is empty); the CSV and the plot
/// show the first seed's. Returns Table 1's mean ± std (cm) over the pairs of their per-pair
/// mean over seeds.
pub fn write(
    out: &Path,
    task: &str,
    method: &str,
    seeds: &[u64],
    all: &[EpisodeRecord],
    obstacles: &[Option<ObstacleMeasures>],
) -> Result<(f64, f64)> {
    anyhow::ensure!(!all.is_empty(), "no episodes to report");
    anyhow::ensure!(
        obstacles.is_empty() || obstacles.len() == all.len(),
        "{} obstacle measures for {} episodes",
        obstacles.len(),
        all.len()
    );
    std::fs::create_dir_all(out)?;
    let per_pair = pairs_per_seed(all.len(), seeds.len());
    let per_seed: Vec<&[EpisodeRecord]> = all.chunks(per_pair).collect();
    let records = per_seed[0];
    let score =
        |pair: usize| -> Vec<f64> { per_seed.iter().map(|r| r[pair].min_distance_cm()).collect() };
    let scores: Vec<f64> = (0..records.len()).map(|p| mean_std(&score(p)).0).collect();
    let (mean_cm, std_cm) = mean_std(&scores);
    let per_seed_mean_cm = per_seed
        .iter()
        .map(|r| {
            mean_std(
                &r.iter()
                    .map(EpisodeRecord::min_distance_cm)
                    .collect::<Vec<_>>(),
            )
            .0
        })
        .collect();
    let pairs = records
        .iter()
        .enumerate()
        .map(|(p, r)| PairResult {
            name: &r.name,
            success: r.outcome.as_ref().map(|o| o.success()),
            checks: r
                .outcome
                .iter()
                .flat_map(|o| &o.checks)
                .map(|c| CheckResult {
                    name: &c.name,
                    value: c.value,
                    passed: c.passed,
                })
                .collect(),
            min_distance_cm: scores[p],
            per_seed_cm: score(p),
            final_distance_cm: *r.distances_cm.last().unwrap_or(&f64::NAN),
            planning_seconds: r.planning_time.as_secs_f64(),
            final_keypoints: &r.final_keypoints,
            goal: &r.goal,
            obstacles: (0..per_seed.len())
                .filter_map(|seed| *obstacles.get(seed * per_pair + p)?)
                .collect(),
        })
        .collect();
    let results = Results {
        task,
        method,
        kernels: KernelLevel::detect(),
        mean_cm,
        std_cm,
        seeds,
        per_seed_mean_cm,
        obstacles: ObstacleSummary::of(obstacles),
        pairs,
    };
    write_file(
        &out.join("results.json"),
        serde_json::to_string_pretty(&results)?.as_bytes(),
    )?;

    let mut csv = String::from("step");
    for r in records {
        csv += &format!(",{}", r.name);
    }
    csv.push('\n');
    let steps = records
        .iter()
        .map(|r| r.distances_cm.len())
        .max()
        .unwrap_or(0);
    for t in 0..steps {
        csv += &t.to_string();
        for r in records {
            csv += &r
                .distances_cm
                .get(t)
                .map_or(String::new(), |d| format!(",{d:.4}"));
        }
        csv.push('\n');
    }
    write_file(&out.join("distances.csv"), csv.as_bytes())?;

    let mut svg = String::new();
    plot(&mut svg, task, method, records)?;
    write_file(&out.join("plot.svg"), svg.as_bytes())?;
    Ok((mean_cm, std_cm))
}

/// Distance against step for every pair (left), and for each pair its final keypoints
/// (solid) against its goal (dashed) seen from above (right, one panel per pair).
fn plot(svg: &mut String, task: &str, method: &str, records: &[EpisodeRecord]) -> Result<()> {
    style::register();
    let columns = records.len().div_ceil(2).max(1);
    let root = SVGBackend::with_string(svg, (400 + 220 * columns as u32, 440)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(400);
    let max_steps = records
        .iter()
        .map(|r| r.distances_cm.len())
        .max()
        .unwrap_or(1);
    let max_distance = records
        .iter()
        .flat_map(|r| r.distances_cm.iter().copied())
        .fold(1.0, f64::max);
    let mut chart = ChartBuilder::on(&left)
        .caption(format!("{method} on {task}: distance to goal"), (SANS, 16))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(0..max_steps, 0.0..max_distance * 1.05)?;
    chart
        .configure_mesh()
        .x_desc("control step")
        .y_desc("cm")
        .draw()?;
    for (i, r) in records.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                r.distances_cm.iter().copied().enumerate(),
                color.stroke_width(2),
            ))?
            .label(r.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;

    let panels = right.split_evenly((2, columns));
    for (i, (panel, r)) in panels.iter().zip(records).enumerate() {
        let (goal, last) = (top_view(&r.goal), top_view(&r.final_keypoints));
        let (x_range, y_range) = square_around(goal.iter().chain(&last));
        let mut top = ChartBuilder::on(panel)
            .caption(
                format!("{} ({:.1} cm)", r.name, r.min_distance_cm()),
                (SANS, 13),
            )
            .margin(6)
            .build_cartesian_2d(x_range, y_range)?;
        let drawn = [
            (goal, RED.to_rgba(), 1, "goal (top view)"),
            (last, BLUE.to_rgba(), 2, "final keypoints"),
        ];
        for (points, color, width, label) in drawn {
            let line =
                top.draw_series(LineSeries::new(points.clone(), color.stroke_width(width)))?;
            // The first panel says which is which, for all of them.
            if i == 0 {
                line.label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], color));
            }
            top.draw_series(points.iter().map(|&p| Circle::new(p, 2, color.filled())))?;
        }
        if i == 0 {
            style::legend(&mut top, 10, SeriesLabelPosition::MiddleRight)?;
        }
    }
    root.present()?;
    Ok(())
}

/// The keypoints of a state (K × 3 values) seen from above: (x, y) each.
pub(crate) fn top_view(state: &[f64]) -> Vec<(f64, f64)> {
    state.chunks_exact(3).map(|k| (k[0], k[1])).collect()
}

/// A square view (x and y ranges, metres) around `points` with 3 cm to spare and at least
/// 10 cm across; ±0.5 m around the origin for no points.
pub(crate) fn square_around<'a>(
    points: impl IntoIterator<Item = &'a (f64, f64)>,
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for &(x, y) in points {
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    if !lo.0.is_finite() {
        (lo, hi) = ((-0.5, -0.5), (0.5, 0.5));
    }
    let half = ((hi.0 - lo.0).max(hi.1 - lo.1) / 2.0 + 0.03).max(0.05);
    let centre = ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0);
    (
        centre.0 - half..centre.0 + half,
        centre.1 - half..centre.1 + half,
    )
}
