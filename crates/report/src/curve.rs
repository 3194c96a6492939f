//! Loss curves as PNG: each step's loss (light) and, past 200 steps, its running mean over 1%
//! of the run (dark), on a log scale. The text uses DejaVu Sans, embedded, so that a machine without
//! fonts draws the same picture.

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use plotters::prelude::*;

use crate::style::{self, SANS};

const SIZE: (u32, u32) = (900, 520);

/// Draws `losses` to `path` (written whole, then renamed into place).
pub fn write_png(path: &Path, title: &str, losses: &[(u64, f32)]) -> Result<()> {
    style::register();
    // The encoder takes the format from the extension, which `write_with` keeps last.
    subdiff_files::write_with(path, |partial| {
        draw(partial, title, losses)
            .map_err(|e| anyhow!("{}: cannot draw the loss curve: {e}", path.display()))
    })
    .with_context(|| format!("writing {}", path.display()))
}

/// A loss tick as people write it: 2.5, 0.31, 0.0042, 3.1e-5.
fn loss_label(v: f32) -> String {
    match v {
        v if v >= 1.0 => format!("{v:.1}"),
        v if v >= 1e-3 => format!("{:.*}", (2 - v.log10().floor() as i32).max(0) as usize, v),
        v => format!("{v:.1e}"),
    }
}

fn draw(path: &Path, title: &str, losses: &[(u64, f32)]) -> Result<(), Box<dyn std::error::Error>> {
    let finite: Vec<(u64, f32)> = losses
        .iter()
        .copied()
        .filter(|&(_, l)| l.is_finite() && l > 0.0)
        .collect();
    let last = finite.last().map_or(1, |&(s, _)| s.max(1));
    let (low, high) = finite
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), &(_, l)| {
            (lo.min(l), hi.max(l))
        });
    let (low, high) = if finite.is_empty() {
        (0.1, 1.0)
    } else {
        (low * 0.9, high * 1.1)
    };
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (SANS, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0..last, (low..high).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("step")
        .y_desc("loss (log scale)")
        .y_labels(8)
        .y_label_formatter(&|v| loss_label(*v))
        .label_style((SANS, 14))
        .draw()?;
    chart.draw_series(LineSeries::new(
        finite.iter().copied(),
        RGBColor(160, 190, 230),
    ))?;
    let window = finite.len() / 100;
    if window > 1 {
        let dark = RGBColor(20, 60, 140);
        let mean = finite.windows(window).map(|w| {
            let sum: f32 = w.iter().map(|&(_, l)| l).sum();
            (w[w.len() - 1].0, sum / w.len() as f32)
        });
        chart
            .draw_series(LineSeries::new(mean, dark.stroke_width(2)))?
            .label(format!("running mean over {window} steps"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], dark));
        style::legend(&mut chart, 14, SeriesLabelPosition::MiddleRight)?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::loss_label;

    #[test]
    fn loss_ticks_read_as_numbers_people_write() {
        let labels: Vec<String> = [2.5f32, 0.314, 0.0425, 0.00421, 3.1e-5]
            .into_iter()
            .map(loss_label)
            .collect();
        assert_eq!(labels, ["2.5", "0.314", "0.0425", "0.00421", "3.1e-5"]);
    }
}
