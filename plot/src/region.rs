//! Region maps: a categorical value on a rectangular (x, y) grid, with boundary
//! curves and marked points on top.

use crate::{draw_err, font, PlotError, DEFAULT_SIZE};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One category of cell (e.g. "stable").
#[derive(Debug, Clone, PartialEq)]
pub struct Category {
    /// Legend label.
    pub name: String,
    /// Fill colour as RGB.
    pub rgb: (u8, u8, u8),
}

/// A curve drawn over the map (e.g. the predicted boundary).
#[derive(Debug, Clone, PartialEq)]
pub struct Overlay {
    /// Legend label.
    pub name: String,
    /// Points in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Line colour as RGB.
    pub rgb: (u8, u8, u8),
}

/// A marked point (e.g. the recommended or the thesis's design).
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Label written next to the point.
    pub label: String,
    /// Position.
    pub at: (f64, f64),
    /// Colour as RGB.
    pub rgb: (u8, u8, u8),
}

/// A categorical map over a grid: `cells[j * xs.len() + i]` is the category index of
/// `(xs[i], ys[j])`. Cells are drawn as rectangles centred on the grid values.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionMap {
    /// Title.
    pub title: String,
    /// x-axis label, with units.
    pub x_label: String,
    /// y-axis label, with units.
    pub y_label: String,
    /// Grid x values, increasing.
    pub xs: Vec<f64>,
    /// Grid y values, increasing.
    pub ys: Vec<f64>,
    /// Category index per cell, row-major in y.
    pub cells: Vec<u8>,
    /// Categories indexed by `cells`.
    pub categories: Vec<Category>,
    /// Curves on top.
    pub overlays: Vec<Overlay>,
    /// Points on top.
    pub markers: Vec<Marker>,
}

fn edges(v: &[f64]) -> Vec<f64> {
    // Cell edges halfway between grid values; the outer cells are symmetric.
    let n = v.len();
    if n == 1 {
        return vec![v[0] - 0.5, v[0] + 0.5];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(v[0] - 0.5 * (v[1] - v[0]));
    for w in v.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    e.push(v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]));
    e
}

/// Horizontal runs of equal category: `(row, first column, last column, category)`.
pub(crate) fn runs(nx: usize, cells: &[u8]) -> Vec<(usize, usize, usize, u8)> {
    let mut out = Vec::new();
    for (j, row) in cells.chunks(nx).enumerate() {
        let mut start = 0;
        for i in 1..=row.len() {
            if i == row.len() || row[i] != row[start] {
                out.push((j, start, i - 1, row[start]));
                start = i;
            }
        }
    }
    out
}

impl RegionMap {
    /// Writes the chart to `path` (`.png` or `.svg`).
    pub fn write(&self, path: &Path) -> Result<(), PlotError> {
        crate::write_file(self, path)
    }

    /// The chart as an SVG document (for inlining in HTML).
    pub fn svg_string(&self) -> Result<String, PlotError> {
        crate::svg_doc(self)
    }
}

impl crate::Chart for RegionMap {
    fn size(&self) -> (u32, u32) {
        DEFAULT_SIZE
    }

    fn check(&self) -> Result<(), PlotError> {
        let inc = |v: &[f64]| v.windows(2).all(|w| w[0] < w[1]) && v.iter().all(|x| x.is_finite());
        if self.xs.is_empty() || self.ys.is_empty() {
            return Err(PlotError::Invalid("region map has an empty axis".into()));
        }
        if !inc(&self.xs) || !inc(&self.ys) {
            return Err(PlotError::Invalid(
                "region map axes must be finite and increasing".into(),
            ));
        }
        if self.cells.len() != self.xs.len() * self.ys.len() {
            return Err(PlotError::Invalid(format!(
                "region map has {} cells for a {}×{} grid",
                self.cells.len(),
                self.xs.len(),
                self.ys.len()
            )));
        }
        if let Some(c) = self
            .cells
            .iter()
            .find(|&&c| c as usize >= self.categories.len())
        {
            return Err(PlotError::Invalid(format!(
                "cell category {c} has no legend entry"
            )));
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
        let (xe, ye) = (edges(&self.xs), edges(&self.ys));
        let (x0, x1) = (xe[0], xe[xe.len() - 1]);
        let (y0, y1) = (ye[0], ye[ye.len() - 1]);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (font::FAMILY, 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(&e)?;
        let colours: Vec<RGBColor> = self
            .categories
            .iter()
            .map(|c| RGBColor(c.rgb.0, c.rgb.1, c.rgb.2))
            .collect();
        let rects = runs(self.xs.len(), &self.cells)
            .into_iter()
            .map(|(j, a, b, c)| {
                Rectangle::new(
                    [(xe[a], ye[j]), (xe[b + 1], ye[j + 1])],
                    colours[c as usize].filled(),
                )
            });
        chart.draw_series(rects).map_err(&e)?;
        for (k, cat) in self.categories.iter().enumerate() {
            let c = colours[k];
            // Legend-only entry: an empty series carrying the category's swatch.
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(&e)?
                .label(&cat.name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], c.filled()));
        }
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style((font::FAMILY, 14))
            .axis_desc_style((font::FAMILY, 16))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(&e)?;
        for o in &self.overlays {
            let c = RGBColor(o.rgb.0, o.rgb.1, o.rgb.2);
            let series = chart
                .draw_series(LineSeries::new(o.points.clone(), c.stroke_width(2)))
                .map_err(&e)?;
            // An empty name draws the curve without a legend entry (e.g. the further
            // pieces of one boundary).
            if !o.name.is_empty() {
                series.label(&o.name).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            }
        }
        for m in &self.markers {
            let c = RGBColor(m.rgb.0, m.rgb.1, m.rgb.2);
            let label = m.label.clone();
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at(m.at)
                        + Cross::new((0, 0), 7, c.stroke_width(3))
                        + Text::new(label, (9, -18), (font::FAMILY, 15).into_font().color(&c)),
                ))
                .map_err(&e)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((font::FAMILY, 14))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(&e)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_cover_every_cell_once() {
        let cells = [0u8, 0, 1, 1, 0, 2, 2, 2, 2, 2];
        let r = runs(5, &cells);
        assert_eq!(
            r,
            vec![(0, 0, 1, 0), (0, 2, 3, 1), (0, 4, 4, 0), (1, 0, 4, 2)]
        );
        let covered: usize = r.iter().map(|(_, a, b, _)| b - a + 1).sum();
        assert_eq!(covered, cells.len());
    }

    #[test]
    fn edges_halfway() {
        assert_eq!(edges(&[0.0, 1.0, 3.0]), vec![-0.5, 0.5, 2.0, 4.0]);
    }

    fn sample() -> RegionMap {
        let xs: Vec<f64> = (0..50).map(|i| i as f64).collect();
        let ys: Vec<f64> = (0..30).map(|j| j as f64 * 0.5).collect();
        let cells = ys
            .iter()
            .flat_map(|y| xs.iter().map(move |x| u8::from(x + 2.0 * y < 40.0)))
            .collect();
        RegionMap {
            title: "region test".into(),
            x_label: "Ke (N/m)".into(),
            y_label: "be (N·s/m)".into(),
            xs,
            ys,
            cells,
            categories: vec![
                Category {
                    name: "unstable".into(),
                    rgb: (240, 180, 180),
                },
                Category {
                    name: "stable".into(),
                    rgb: (180, 230, 180),
                },
            ],
            overlays: vec![Overlay {
                name: "boundary".into(),
                points: vec![(0.0, 20.0), (40.0, 0.0)],
                rgb: (0, 0, 0),
            }],
            markers: vec![Marker {
                label: "pick".into(),
                at: (10.0, 5.0),
                rgb: (0, 0, 200),
            }],
        }
    }

    #[test]
    fn writes_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("plot-region-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let m = sample();
        for f in ["m.png", "m.svg"] {
            m.write(&dir.join(f)).unwrap();
        }
        let svg = std::fs::read_to_string(dir.join("m.svg")).unwrap();
        assert!(svg.contains("region test") && svg.contains("pick") && svg.contains("stable"));
    }

    #[test]
    fn rejects_inconsistent_maps() {
        let dir = std::env::temp_dir();
        let mut m = sample();
        m.cells.pop();
        assert!(m.write(&dir.join("bad.png")).is_err());
        let mut m = sample();
        m.cells[0] = 7;
        assert!(m.write(&dir.join("bad.png")).is_err());
        let mut m = sample();
        m.xs[1] = m.xs[0];
        assert!(m.write(&dir.join("bad.png")).is_err());
    }
}
