//! The plots' font: DejaVu Sans, embedded and registered with plotters as "sans-serif" (once
//! per process), so that a machine without fonts draws the same SVGs and PNGs.

use std::sync::Once;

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
