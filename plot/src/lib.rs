//! # plot — PNG and SVG charts with a compiled-in font
//!
//! Four chart kinds cover everything hapticnet draws: [`LineChart`] (time series such
//! as `C` and `X` of both users), [`RegionMap`] (a categorical map over a 2-D
//! parameter grid, e.g. Jury-stable (Ke, be), with boundary lines and marked points),
//! [`BarChart`] (histograms) and [`PoleMap`] (poles against the unit circle). Each
//! writes PNG or SVG files, or returns an SVG document for inlining in HTML.
//!
//! The DejaVu Sans font is compiled into the binary (`assets/DejaVuSans.ttf`, Bitstream
//! Vera licence in `assets/DejaVuSans-LICENSE.txt`) and registered with plotters'
//! `ab_glyph` text backend, so no system font library (fontconfig/freetype) is needed.

mod bars;
mod font;
mod line;
mod poles;
mod region;

pub use bars::BarChart;
pub use line::{LineChart, Panel, Series};
pub use poles::PoleMap;
pub use region::{Category, Marker, Overlay, RegionMap};

use std::path::Path;

/// Why a chart could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The chart has nothing to draw or inconsistent dimensions.
    #[error("invalid chart: {0}")]
    Invalid(String),
    /// The drawing backend failed (e.g. the file could not be written).
    #[error("drawing {path}: {message}")]
    Draw {
        /// The output file.
        path: String,
        /// The backend's message.
        message: String,
    },
}

/// Output format, chosen from the file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Portable Network Graphics.
    Png,
    /// Scalable Vector Graphics.
    Svg,
}

impl Format {
    /// The format of `path` from its extension (`.png` or `.svg`).
    pub fn of(path: &Path) -> Result<Format, PlotError> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("png") => Ok(Format::Png),
            Some("svg") => Ok(Format::Svg),
            _ => Err(PlotError::Invalid(format!(
                "{}: output must end in .png or .svg",
                path.display()
            ))),
        }
    }
}

/// Default chart size in pixels.
pub const DEFAULT_SIZE: (u32, u32) = (1000, 600);

fn draw_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError::Draw {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}
