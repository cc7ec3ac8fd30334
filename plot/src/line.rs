//! Line charts: one or more stacked panels sharing the x axis.

use crate::{draw_err, font, PlotError, DEFAULT_SIZE};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One named curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label.
    pub name: String,
    /// `(x, y)` points in x order.
    pub points: Vec<(f64, f64)>,
}

/// A panel: one y axis with its curves.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// y-axis label, with units.
    pub y_label: String,
    /// Curves drawn in this panel.
    pub series: Vec<Series>,
}

/// A chart of stacked panels sharing one x axis.
#[derive(Debug, Clone, PartialEq)]
pub struct LineChart {
    /// Title over the first panel.
    pub title: String,
    /// x-axis label, with units.
    pub x_label: String,
    /// Panels from top to bottom.
    pub panels: Vec<Panel>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// Keeps the first, minimum, maximum and last point of each of `buckets` equal x
/// ranges, so a curve of any length draws the same envelope with few points.
pub(crate) fn decimate(points: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    if points.len() <= 4 * buckets || buckets == 0 {
        return points.to_vec();
    }
    let per = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(4 * buckets);
    for chunk in points.chunks(per) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let mut idx = [0, lo, hi, chunk.len() - 1];
        idx.sort_unstable();
        let mut last = usize::MAX;
        for i in idx {
            if i != last {
                out.push(chunk[i]);
                last = i;
            }
        }
    }
    out
}

fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    if hi - lo < 1e-12 * (1.0 + hi.abs()) {
        let pad = 1e-3 * (1.0 + hi.abs());
        return Some((lo - pad, hi + pad));
    }
    let pad = 0.05 * (hi - lo);
    Some((lo - pad, hi + pad))
}

impl LineChart {
    /// Writes the chart to `path` (`.png` or `.svg`).
    pub fn write(&self, path: &Path) -> Result<(), PlotError> {
        crate::write_file(self, path)
    }

    /// The chart as an SVG document (for inlining in HTML).
    pub fn svg_string(&self) -> Result<String, PlotError> {
        crate::svg_doc(self)
    }
}

impl crate::Chart for LineChart {
    fn size(&self) -> (u32, u32) {
        let h = (DEFAULT_SIZE.1 / 2).max(300) * self.panels.len() as u32 + 60;
        (DEFAULT_SIZE.0, h)
    }

    fn check(&self) -> Result<(), PlotError> {
        if self.panels.is_empty() || self.panels.iter().all(|p| p.series.is_empty()) {
            return Err(PlotError::Invalid("line chart has no series".into()));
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
        let root = root.titled(&self.title, (font::FAMILY, 22)).map_err(&e)?;
        let areas = root.split_evenly((self.panels.len(), 1));
        let all = self
            .panels
            .iter()
            .flat_map(|p| p.series.iter())
            .flat_map(|s| s.points.iter().map(|p| p.0));
        let (x0, x1) = range(all).ok_or_else(|| PlotError::Invalid("no finite x".into()))?;
        let mut colour = 0;
        for (k, (panel, area)) in self.panels.iter().zip(areas.iter()).enumerate() {
            let ys = panel
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1));
            let (y0, y1) = range(ys).unwrap_or((-1.0, 1.0));
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(if k + 1 == self.panels.len() { 40 } else { 20 })
                .y_label_area_size(80)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(&e)?;
            let mut mesh = chart.configure_mesh();
            mesh.y_desc(&panel.y_label)
                .label_style((font::FAMILY, 14))
                .axis_desc_style((font::FAMILY, 16));
            if k + 1 == self.panels.len() {
                mesh.x_desc(&self.x_label);
            }
            mesh.draw().map_err(&e)?;
            for s in &panel.series {
                let c = PALETTE[colour % PALETTE.len()];
                colour += 1;
                let pts: Vec<(f64, f64)> = decimate(&s.points, 2000)
                    .into_iter()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .collect();
                chart
                    .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                    .map_err(&e)?
                    .label(&s.name)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font((font::FAMILY, 14))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(&e)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimate_keeps_extremes_and_ends() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64, ((i * 7919) % 1000) as f64))
            .collect();
        let d = decimate(&pts, 100);
        assert!(d.len() <= 400);
        assert_eq!(d.first(), pts.first());
        assert_eq!(d.last(), pts.last());
        let max = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let min = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert_eq!(max(&d), max(&pts));
        assert_eq!(min(&d), min(&pts));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn writes_png_and_svg_with_text() {
        let dir = std::env::temp_dir().join(format!("plot-line-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let chart = LineChart {
            title: "test chart".into(),
            x_label: "t (s)".into(),
            panels: vec![Panel {
                y_label: "C (N)".into(),
                series: vec![Series {
                    name: "sin".into(),
                    points: (0..500)
                        .map(|i| (i as f64 * 0.01, (i as f64 * 0.05).sin()))
                        .collect(),
                }],
            }],
        };
        for f in ["a.png", "a.svg"] {
            let p = dir.join(f);
            chart.write(&p).unwrap();
            assert!(std::fs::metadata(&p).unwrap().len() > 1000, "{f} too small");
        }
        let svg = std::fs::read_to_string(dir.join("a.svg")).unwrap();
        assert!(svg.contains("test chart") && svg.contains("C (N)"));
        assert!(chart.write(&dir.join("a.txt")).is_err());
        let empty = LineChart {
            panels: vec![],
            ..chart
        };
        assert!(empty.write(&dir.join("b.png")).is_err());
    }
}
