//! `subdiff account`: where a method's notebook episodes end, read from their kept records —
//! the placement of the notebook against its goal ([`Placement`]) and, at the last
//! regeneration, the level the chain came from, its largest d̂, its length and how much of it
//! the tracker still followed at the end; and over the episode, how many regenerations stopped
//! at level 0, for how many steps the tracker followed the goal alone, and the hinge's angle
//! from closed every [`HINGE_EVERY`] steps (how the notebook was laid and whether it closed).

use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use subdiff_tasks::{EpisodeRecord, Placement, hinge_from_closed};

/// Steps between the hinge angles of an episode's line.
const HINGE_EVERY: usize = 25;

/// Options of `subdiff account`.
#[derive(clap::Args)]
pub struct AccountArgs {
    /// Folders of kept episodes (`runs/table/notebook-<set>-<row>/episodes`, or an `eval`
    /// folder's `episodes`), one section each.
    #[arg(required = true)]
    folders: Vec<PathBuf>,
}

/// Prints, for each folder, a line per episode and the count of each placement.
pub fn run(args: &AccountArgs) -> Result<()> {
    for folder in &args.folders {
        print!(
            "{}",
            section(
                &folder.display().to_string(),
                &subdiff_experiment::store::read_folder(folder)?
            )?
        );
    }
    Ok(())
}

/// One folder's markdown: its episodes' lines, then the placements counted; an error naming
/// the folder and episode if one is not the notebook's.
fn section(name: &str, episodes: &[(String, EpisodeRecord)]) -> Result<String> {
    let mut text = format!(
        "\n### {name}\n\n| episode | min (cm) | final (cm) | final, per keypoint (cm) | \
         placement | A, B (cm) | flipped | level | largest d̂ | chain | left | level 0 | goal alone | \
         hinge from closed every {HINGE_EVERY} steps (°) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    let mut counts = BTreeMap::<&str, usize>::new();
    for (stem, record) in episodes {
        let placement =
            Placement::of(&record.final_keypoints, &record.goal).with_context(|| {
                format!(
                    "{name}: {stem} is not a notebook episode (its keypoints are not 10 points)"
                )
            })?;
        *counts.entry(placement.name()).or_default() += 1;
        let [a, b] = placement.cover_cm;
        let flipped = match placement.flipped {
            [false, false] => "",
            [true, false] => "A",
            [false, true] => "B",
            [true, true] => "A, B",
        };
        let generations: Vec<_> = record
            .steps
            .iter()
            .filter_map(|s| s.generation.as_ref())
            .collect();
        let last = match generations.last() {
            Some(g) => format!("{} | {:.1} | {}", g.level, g.max_distance, g.chain.len()),
            None => "| |".into(),
        };
        let left = record.steps.last().map_or(0, |s| s.subgoals);
        let level0 = generations.iter().filter(|g| g.level == 0).count();
        let alone = record.steps.iter().filter(|s| s.subgoals == 1).count();
        let final_cm = record.distances_cm.last().copied().unwrap_or(f64::NAN);
        let hinge: Vec<String> = record
            .trajectory
            .iter()
            .step_by(HINGE_EVERY)
            .map(|state| hinge_from_closed(state).map_or("?".into(), |h| format!("{h:.0}")))
            .collect();
        let _ = writeln!(
            text,
            "| {stem} | {:.2} | {final_cm:.2} | {:.2} | {} | {a:.1}, {b:.1} | {flipped} | {last} | \
             {left} | {level0} of {} | {alone} of {} | {} |",
            record.min_distance_cm(),
            (a + b) / 2.0,
            placement.name(),
            generations.len(),
            record.steps.len(),
            hinge.join(" "),
        );
    }
    text += "\n";
    for (name, count) in counts {
        let _ = writeln!(text, "- {name}: {count} of {}", episodes.len());
    }
    Ok(text)
}
