//! One episode's picture (`episodes/<pair>-seed<s>-steps<n>.svg`): the number of subgoals
//! followed against the control step (left), and a top view (right) of the start (grey), the
//! goal (red, dashed), the final keypoints (blue) and the chain generated at a few
//! regeneration steps with subgoals before the goal (one colour each, every subgoal a thin
//! line).

use std::path::Path;

use anyhow::Result;
use plotters::prelude::*;
use subdiff_tasks::EpisodeRecord;

use crate::results::{square_around, top_view};
use crate::style::{self, SANS};
use crate::write_file;

/// Regeneration steps drawn in the top view.
const SHOWN: usize = 4;

/// Draws `record` into the SVG file `path`.
pub fn write(path: &Path, record: &EpisodeRecord) -> Result<()> {
    let mut svg = String::new();
    draw(&mut svg, record)?;
    write_file(path, svg.as_bytes())
}

fn draw(svg: &mut String, record: &EpisodeRecord) -> Result<()> {
    style::register();
    let root = SVGBackend::with_string(svg, (900, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(440);

    let counts: Vec<(usize, usize)> = record
        .steps
        .iter()
        .enumerate()
        .map(|(t, s)| (t, s.subgoals))
        .collect();
    let most = counts.iter().map(|c| c.1).max().unwrap_or(1).max(1);
    let mut chart = ChartBuilder::on(&left)
        .caption(format!("{}: subgoals followed", record.name), (SANS, 15))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(35)
        .build_cartesian_2d(0..counts.len().max(1), 0..most + 1)?;
    chart
        .configure_mesh()
        .x_desc("control step")
        .y_desc("subgoals")
        .draw()?;
    chart.draw_series(LineSeries::new(counts, BLUE.stroke_width(2)))?;

    let generations: Vec<(usize, &Vec<Vec<f64>>)> = record
        .steps
        .iter()
        .enumerate()
        .filter_map(|(t, s)| s.generation.as_ref().map(|g| (t, &g.chain)))
        // A chain of the goal alone says nothing the goal does not.
        .filter(|(_, chain)| chain.len() > 1)
        .collect();
    let every = generations.len().div_ceil(SHOWN).max(1);
    let shown: Vec<_> = generations.into_iter().step_by(every).collect();
    let mut points: Vec<(f64, f64)> = [
        &record.goal,
        &record.final_keypoints,
        &record.start_keypoints,
    ]
    .iter()
    .flat_map(|v| top_view(v))
    .collect();
    points.extend(
        shown
            .iter()
            .flat_map(|(_, c)| c.iter().flat_map(|s| top_view(s))),
    );
    let (x_range, y_range) = square_around(&points);
    let mut top = ChartBuilder::on(&right)
        .caption(
            format!("top view ({:.1} cm at best)", record.min_distance_cm()),
            (SANS, 15),
        )
        .margin(10)
        .x_label_area_size(25)
        .y_label_area_size(35)
        .build_cartesian_2d(x_range, y_range)?;
    top.configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()?;
    for (i, (t, chain)) in shown.iter().enumerate() {
        let color = Palette99::pick(i + 2).to_rgba();
        for subgoal in chain.iter() {
            top.draw_series(LineSeries::new(
                top_view(subgoal),
                color.mix(0.5).stroke_width(1),
            ))?;
        }
        top.draw_series(std::iter::once(Circle::new((0.0, 0.0), 0, color)))?
            .label(format!("chain at step {t}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], color));
    }
    let series: [(&[f64], RGBAColor, &str); 3] = [
        (
            &record.start_keypoints,
            RGBAColor(128, 128, 128, 1.0),
            "start",
        ),
        (&record.goal, RED.to_rgba(), "goal"),
        (&record.final_keypoints, BLUE.to_rgba(), "final"),
    ];
    for (state, color, label) in series {
        top.draw_series(LineSeries::new(top_view(state), color.stroke_width(2)))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], color));
        top.draw_series(
            top_view(state)
                .into_iter()
                .map(|p| Circle::new(p, 2, color.filled())),
        )?;
    }
    style::legend(&mut top, 11, SeriesLabelPosition::MiddleRight)?;
    root.present()?;
    Ok(())
}
