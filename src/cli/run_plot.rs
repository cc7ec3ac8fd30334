//! The plot of a recorded run: `C` and `X` of both users against time, as
//! `plot.png` and `plot.svg` in the run directory.

use anyhow::{Context, Result};
use plot::{LineChart, Panel, Series};
use sim::netloop::record::UserRow;
use std::path::{Path, PathBuf};

const AXES: [&str; 3] = ["x", "y", "z"];

/// The chart of C and X of both users; `c1_steady_n` (the predicted steady state of
/// `C_1`, N) is drawn as a reference.
pub fn chart(
    u1: &[UserRow],
    u2: &[UserRow],
    axis: usize,
    c1_steady_n: Option<f64>,
    title: &str,
) -> LineChart {
    let a = AXES[axis];
    let series = |rows: &[UserRow], name: String, f: &dyn Fn(&UserRow) -> f64| Series {
        name,
        points: rows.iter().map(|r| (r.t_s, f(r))).collect(),
    };
    let mut c_series = vec![
        series(u1, format!("C_{a} user 1"), &|r| r.c[axis]),
        series(u2, format!("C_{a} user 2"), &|r| r.c[axis]),
    ];
    if let (Some(c), Some(last)) = (c1_steady_n, u1.last()) {
        c_series.push(Series {
            name: "C_1 steady state (predicted)".into(),
            points: vec![(0.0, c), (last.t_s, c)],
        });
    }
    LineChart {
        title: title.to_string(),
        x_label: "t (s)".into(),
        panels: vec![
            Panel {
                y_label: format!("C_{a} (N)"),
                series: c_series,
            },
            Panel {
                y_label: format!("X_{a} (m/s)"),
                series: vec![
                    series(u1, format!("X_{a} user 1"), &|r| r.x[axis]),
                    series(u2, format!("X_{a} user 2"), &|r| r.x[axis]),
                ],
            },
        ],
    }
}

/// Writes `plot.png` and `plot.svg` for the rows of both users; returns their paths.
pub fn write(
    dir: &Path,
    u1: &[UserRow],
    u2: &[UserRow],
    axis: usize,
    c1_steady_n: Option<f64>,
    title: &str,
) -> Result<Vec<PathBuf>> {
    let chart = chart(u1, u2, axis, c1_steady_n, title);
    let mut out = Vec::new();
    for f in ["plot.png", "plot.svg"] {
        let p = dir.join(f);
        chart
            .write(&p)
            .with_context(|| format!("write {}", p.display()))?;
        out.push(p);
    }
    Ok(out)
}
