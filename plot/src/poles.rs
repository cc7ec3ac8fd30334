//! Pole maps: points in the complex z-plane against the unit circle.

use crate::{draw_err, font, PlotError};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Closed-loop poles against the unit circle (equal axis scales).
#[derive(Debug, Clone, PartialEq)]
pub struct PoleMap {
    /// Title.
    pub title: String,
    /// Poles as `(re, im)`.
    pub poles: Vec<(f64, f64)>,
}

const SIZE: (u32, u32) = (640, 640);

impl PoleMap {
    /// Writes the chart to `path` (`.png` or `.svg`).
    pub fn write(&self, path: &Path) -> Result<(), PlotError> {
        crate::write_file(self, path)
    }

    /// The chart as an SVG document (for inlining in HTML).
    pub fn svg_string(&self) -> Result<String, PlotError> {
        crate::svg_doc(self)
    }
}

impl crate::Chart for PoleMap {
    fn size(&self) -> (u32, u32) {
        SIZE
    }

    fn check(&self) -> Result<(), PlotError> {
        if self
            .poles
            .iter()
            .any(|p| !p.0.is_finite() || !p.1.is_finite())
        {
            return Err(PlotError::Invalid("poles must be finite".into()));
        }
        Ok(())
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        path: &Path,
    ) -> Result<(), PlotError> {
        let e = draw_err(path);
        root.fill(&WHITE).map_err(&e)?;
        let r = self
            .poles
            .iter()
            .map(|p| p.0.abs().max(p.1.abs()))
            .fold(1.0, f64::max)
            * 1.15;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (font::FAMILY, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(-r..r, -r..r)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("Re z")
            .y_desc("Im z")
            .label_style((font::FAMILY, 13))
            .draw()
            .map_err(&e)?;
        let circle: Vec<(f64, f64)> = (0..=360)
            .map(|k| {
                let a = k as f64 * std::f64::consts::PI / 180.0;
                (a.cos(), a.sin())
            })
            .collect();
        chart
            .draw_series(LineSeries::new(circle, BLACK.stroke_width(1)))
            .map_err(&e)?
            .label("unit circle")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        let red = RGBColor(214, 39, 40);
        chart
            .draw_series(
                self.poles
                    .iter()
                    .map(|p| Cross::new(*p, 6, red.stroke_width(2))),
            )
            .map_err(&e)?
            .label("closed-loop poles")
            .legend(move |(x, y)| Cross::new((x + 10, y), 5, red.stroke_width(2)));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((font::FAMILY, 13))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(&e)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_inlines() {
        let dir = std::env::temp_dir().join(format!("plot-poles-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let m = PoleMap {
            title: "poles".into(),
            poles: vec![(0.99, 0.0), (0.5, 0.4), (0.5, -0.4), (1.2, 0.0)],
        };
        m.write(&dir.join("p.png")).unwrap();
        m.write(&dir.join("p.svg")).unwrap();
        assert!(m.svg_string().unwrap().contains("unit circle"));
        let bad = PoleMap {
            title: "x".into(),
            poles: vec![(f64::NAN, 0.0)],
        };
        assert!(bad.svg_string().is_err());
    }
}
