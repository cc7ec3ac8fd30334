//! The compiled-in font and its one-time registration with plotters.

use plotters::style::FontStyle;
use std::sync::Once;

/// Family name under which the embedded font is registered.
pub(crate) const FAMILY: &str = "sans-serif";

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Registers the embedded font for every style plotters may ask for (idempotent).
pub(crate) fn ensure_registered() {
    REGISTER.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            // The bytes are a valid TrueType font compiled in; failure would be a
            // build defect, caught by the tests that render text.
            let _ = plotters::style::register_font(FAMILY, style, FONT);
        }
    });
}
