//! How every plot here looks: the font, DejaVu Sans, embedded and registered with plotters as
//! "sans-serif" (once per process), so that a machine without fonts draws the same SVGs and
//! PNGs; and the legend's box.

use std::sync::Once;

use plotters::chart::{ChartContext, SeriesLabelPosition};
use plotters::coord::CoordTranslate;
use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::{BLACK, Color, DrawingBackend, WHITE};
use plotters::style::{FontStyle, register_font};

/// The family name the plots ask for.
pub const SANS: &str = "sans-serif";

/// Registers the font; call before drawing any text.
pub fn register() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        register_font(SANS, FontStyle::Normal, dejavu::sans::regular())
            .unwrap_or_else(|_| unreachable!("DejaVu Sans is a valid font"));
    });
}

/// Draws `chart`'s legend at `position`: `size`-point text in a white box with a black border.
pub fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    size: u32,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((SANS, size))
        .draw()
}
