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

/// What the shared writers need of a chart.
pub(crate) trait Chart {
    /// Canvas size in pixels.
    fn size(&self) -> (u32, u32);
    /// Refuses charts that cannot be drawn.
    fn check(&self) -> Result<(), PlotError>;
    /// Draws onto `root` (`path` names the output in errors).
    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
        path: &Path,
    ) -> Result<(), PlotError>;
}

/// Writes any chart as PNG or SVG by the file extension.
pub(crate) fn write_file<C: Chart>(c: &C, path: &Path) -> Result<(), PlotError> {
    use plotters::prelude::*;
    c.check()?;
    font::ensure_registered();
    match Format::of(path)? {
        Format::Png => {
            let root = BitMapBackend::new(path, c.size()).into_drawing_area();
            c.draw(&root, path)?;
            root.present().map_err(draw_err(path))
        }
        Format::Svg => {
            let root = SVGBackend::new(path, c.size()).into_drawing_area();
            c.draw(&root, path)?;
            root.present().map_err(draw_err(path))
        }
    }
}

/// Any chart as an SVG document.
pub(crate) fn svg_doc<C: Chart>(c: &C) -> Result<String, PlotError> {
    use plotters::prelude::*;
    c.check()?;
    font::ensure_registered();
    let here = Path::new("<svg>");
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, c.size()).into_drawing_area();
        c.draw(&root, here)?;
        root.present().map_err(draw_err(here))?;
    }
    Ok(s)
}

fn draw_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError::Draw {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}
