//! The line that reports an episode, as `eval` and `table` print it.

use subdiff_tasks::{EpisodeRecord, ObstacleMeasures};

/// The line that reports an episode: its score, its times, its failed checks and its
/// obstacle measures, and whether it was kept.
pub fn line(
    record: &EpisodeRecord,
    seed: u64,
    measures: Option<ObstacleMeasures>,
    kept: bool,
) -> String {
    let diverged = record.diverged.as_ref().map_or(String::new(), |d| {
        format!("; ended early: the simulation {d}")
    });
    let checks = record.outcome.as_ref().map_or(String::new(), |outcome| {
        let failed: Vec<String> = outcome
            .checks
            .iter()
            .filter(|c| !c.passed)
            .map(|c| format!("{} = {:.3}", c.name, c.value))
            .collect();
        if failed.is_empty() {
            "; success".into()
        } else {
            format!("; failed: {}", failed.join(", "))
        }
    });
    let against = measures.map_or(String::new(), |m| {
        format!(
            "; obstacle clearance {:.2} cm, subgoal keypoints inside {} of {}",
            100.0 * m.gripper_clearance,
            m.subgoal_keypoints_inside,
            m.subgoal_keypoints
        )
    });
    format!(
        "{:>16} seed {seed}: min distance {:5.2} cm (final {:5.2} cm; {:.1} s generating, {:.1} s planning){diverged}{checks}{against}{}",
        record.name,
        record.min_distance_cm(),
        record.distances_cm.last().unwrap_or(&f64::NAN),
        record.generation_seconds(),
        record.planning_time.as_secs_f64(),
        if kept { " (kept)" } else { "" },
    )
}
