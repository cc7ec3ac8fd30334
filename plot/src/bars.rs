//! Bar charts (histograms with labelled bins).

use crate::{draw_err, font, PlotError, DEFAULT_SIZE};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A bar chart: one bar per labelled bin.
#[derive(Debug, Clone, PartialEq)]
pub struct BarChart {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// `(bin label, value)` in display order.
    pub bars: Vec<(String, f64)>,
    /// Draw the y axis logarithmically (values ≤ 0 are drawn at the axis floor).
    pub log_y: bool,
}

impl BarChart {
    /// Writes the chart to `path` (`.png` or `.svg`).
    pub fn write(&self, path: &Path) -> Result<(), PlotError> {
        crate::write_file(self, path)
    }

    /// The chart as an SVG document (for inlining in HTML).
    pub fn svg_string(&self) -> Result<String, PlotError> {
        crate::svg_doc(self)
    }
}

impl crate::Chart for BarChart {
    fn size(&self) -> (u32, u32) {
        (DEFAULT_SIZE.0, DEFAULT_SIZE.1 * 2 / 3)
    }

    fn check(&self) -> Result<(), PlotError> {
        if self.bars.is_empty() {
            return Err(PlotError::Invalid("bar chart has no bars".into()));
        }
        if self.bars.iter().any(|b| !b.1.is_finite()) {
            return Err(PlotError::Invalid("bar values must be finite".into()));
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
        let n = self.bars.len();
        let max = self.bars.iter().map(|b| b.1).fold(0.0, f64::max).max(1e-12);
        let labels: Vec<String> = self.bars.iter().map(|b| b.0.clone()).collect();
        let fmt_x = move |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-9 && i >= 0.0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        };
        let mut b = ChartBuilder::on(root);
        b.caption(&self.title, (font::FAMILY, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70);
        let bar_rgb = RGBColor(31, 119, 180);
        if self.log_y {
            let floor = self
                .bars
                .iter()
                .map(|b| b.1)
                .filter(|v| *v > 0.0)
                .fold(f64::INFINITY, f64::min)
                .min(max)
                * 0.5;
            let mut chart = b
                .build_cartesian_2d(-0.5..n as f64 - 0.5, (floor..max * 2.0).log_scale())
                .map_err(&e)?;
            chart
                .configure_mesh()
                .x_desc(&self.x_label)
                .y_desc(&self.y_label)
                .x_labels(n.min(40))
                .x_label_formatter(&fmt_x)
                .label_style((font::FAMILY, 13))
                .draw()
                .map_err(&e)?;
            chart
                .draw_series(self.bars.iter().enumerate().filter(|(_, b)| b.1 > 0.0).map(
                    |(i, b)| {
                        Rectangle::new(
                            [(i as f64 - 0.4, floor), (i as f64 + 0.4, b.1)],
                            bar_rgb.filled(),
                        )
                    },
                ))
                .map_err(&e)?;
        } else {
            let mut chart = b
                .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..max * 1.1)
                .map_err(&e)?;
            chart
                .configure_mesh()
                .x_desc(&self.x_label)
                .y_desc(&self.y_label)
                .x_labels(n.min(40))
                .x_label_formatter(&fmt_x)
                .label_style((font::FAMILY, 13))
                .draw()
                .map_err(&e)?;
            chart
                .draw_series(self.bars.iter().enumerate().map(|(i, b)| {
                    Rectangle::new(
                        [(i as f64 - 0.4, 0.0), (i as f64 + 0.4, b.1)],
                        bar_rgb.filled(),
                    )
                }))
                .map_err(&e)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_inlines() {
        let dir = std::env::temp_dir().join(format!("plot-bars-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut c = BarChart {
            title: "effective delay".into(),
            x_label: "ticks".into(),
            y_label: "count".into(),
            bars: vec![("1".into(), 990.0), ("2".into(), 7.0), ("3".into(), 0.0)],
            log_y: false,
        };
        c.write(&dir.join("b.png")).unwrap();
        c.log_y = true;
        c.write(&dir.join("b.svg")).unwrap();
        let s = c.svg_string().unwrap();
        assert!(s.contains("<svg") && s.contains("effective delay"));
        c.bars.clear();
        assert!(c.svg_string().is_err());
    }
}
