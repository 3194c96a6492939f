//! `report.html`: one self-contained page (no network) per evaluation run, drawn from the
//! per-step records eval keeps. Per episode: a top view that plays the episode (play/pause and
//! a step slider; `#episode=E&step=T` in the URL sets both, autoplay off) of the keypoints,
//! the goal, the chain of subgoals followed at that step, the gripper's path and the
//! obstacles' footprints; the distance to the goal and the number of subgoals against the
//! step; and the summary table. The data goes in as JSON, the drawing is the page's own script
//! (`page.html`) on canvases.

use std::path::Path;

use anyhow::Result;
use serde::Serialize;
use subdiff_sdf::{Scene, Shape};
use subdiff_tasks::{EpisodeRecord, Task};

use crate::results::pairs_per_seed;
use crate::write_file;

/// The page's markup, style and script; `/*DATA*/` stands for the run's JSON.
const TEMPLATE: &str = include_str!("page.html");

/// Top-view coordinates are rounded to 0.1 mm: the page stays small.
fn xy(point: &[f64]) -> [f64; 2] {
    [round(point[0]), round(point[1])]
}

fn round(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}

#[derive(Serialize)]
struct Page<'a> {
    task: &'a str,
    planner: &'a str,
    /// Pairs of keypoint indices drawn as the object's edges.
    edges: Vec<[usize; 2]>,
    episodes: Vec<EpisodeView<'a>>,
}

#[derive(Serialize)]
struct EpisodeView<'a> {
    name: &'a str,
    seed: u64,
    min_cm: f64,
    final_cm: f64,
    success: Option<bool>,
    diverged: Option<&'a str>,
    planning_s: f64,
    distances_cm: &'a [f64],
    /// Keypoints `[T+1][K][2]`, start first (empty for records kept before it was recorded).
    trajectory: Vec<Vec<[f64; 2]>>,
    gripper: Vec<[f64; 2]>,
    goal: Vec<[f64; 2]>,
    /// Subgoals followed at each step (the last of the latest chain).
    subgoals: Vec<usize>,
    /// The chains generated, with the step each was generated at.
    chains: Vec<ChainView>,
    obstacles: Vec<Footprint>,
}

#[derive(Serialize)]
struct ChainView {
    step: usize,
    level: usize,
    subgoals: Vec<Vec<[f64; 2]>>,
}

/// An obstacle seen from above: a polygon (a box's top face) or a disc.
#[derive(Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum Footprint {
    Polygon { points: Vec<[f64; 2]> },
    Disc { center: [f64; 2], radius: f64 },
}

impl Footprint {
    /// The footprint of an upright solid; none for planes (the floor, the table top).
    fn of(shape: &Shape) -> Option<Self> {
        match shape {
            Shape::Plane { .. } => None,
            Shape::Sphere { center, radius } => Some(Self::Disc {
                center: xy(center),
                radius: *radius,
            }),
            Shape::Box { pose, half_extents } => {
                let [hx, hy, hz] = *half_extents;
                let corners = [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]];
                let points = corners
                    .iter()
                    .map(|&[x, y]| xy(&pose.to_world([x, y, hz])))
                    .collect();
                Some(Self::Polygon { points })
            }
            Shape::Capsule { pose, radius, .. } | Shape::Cylinder { pose, radius, .. } => {
                Some(Self::Disc {
                    center: xy(&pose.position),
                    radius: *radius,
                })
            }
        }
    }
}

/// Writes the page of `records` (each with its pair's obstacles in `obstacles`) to `path`.
pub fn write(
    path: &Path,
    task: &dyn Task,
    planner: &str,
    seeds: &[u64],
    records: &[EpisodeRecord],
    obstacles: &[&Scene],
) -> Result<()> {
    anyhow::ensure!(records.len() == obstacles.len(), "one scene per episode");
    let per_seed = pairs_per_seed(records.len(), seeds.len());
    let episodes = records
        .chunks(per_seed)
        .zip(obstacles.chunks(per_seed))
        .zip(seeds)
        .flat_map(|((records, scenes), &seed)| {
            records
                .iter()
                .zip(scenes)
                .map(move |(record, scene)| view(record, seed, scene))
        })
        .collect();
    let page = Page {
        task: task.name(),
        planner,
        edges: edges(task, task.model().num_keypoints()),
        episodes,
    };
    // `</` inside the JSON would end the script element early.
    let json = serde_json::to_string(&page)?.replace("</", "<\\/");
    write_file(path, TEMPLATE.replace("/*DATA*/", &json).as_bytes())
}

/// The object's edges: its surface's segments and quadrilaterals' sides, or the keypoints in
/// order.
fn edges(task: &dyn Task, k: usize) -> Vec<[usize; 2]> {
    let surface = task.surface();
    let mut edges = surface.segments.clone();
    for quad in &surface.quads {
        edges.extend((0..4).map(|i| [quad[i], quad[(i + 1) % 4]]));
    }
    if edges.is_empty() {
        edges = (1..k).map(|i| [i - 1, i]).collect();
    }
    edges
}

fn view<'a>(record: &'a EpisodeRecord, seed: u64, scene: &Scene) -> EpisodeView<'a> {
    let points = |state: &[f64]| state.chunks_exact(3).map(xy).collect::<Vec<_>>();
    let chains = record
        .steps
        .iter()
        .enumerate()
        .filter_map(|(step, s)| {
            let generation = s.generation.as_ref()?;
            Some(ChainView {
                step,
                level: generation.level,
                subgoals: generation.chain.iter().map(|g| points(g)).collect(),
            })
        })
        .collect();
    EpisodeView {
        name: &record.name,
        seed,
        min_cm: record.min_distance_cm(),
        final_cm: record.distances_cm.last().copied().unwrap_or(f64::NAN),
        success: record.outcome.as_ref().map(|o| o.success()),
        diverged: record.diverged.as_deref(),
        planning_s: record.planning_time.as_secs_f64(),
        distances_cm: &record.distances_cm,
        trajectory: record.trajectory.iter().map(|s| points(s)).collect(),
        gripper: record.gripper.iter().map(|g| xy(g)).collect(),
        goal: points(&record.goal),
        subgoals: record.steps.iter().map(|s| s.subgoals).collect(),
        chains,
        obstacles: scene.shapes().iter().filter_map(Footprint::of).collect(),
    }
}
