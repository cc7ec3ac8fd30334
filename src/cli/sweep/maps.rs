//! Sweep maps and boundary statements on whichever numeric axes vary: x is the first
//! varied of be, d, Ke, k, b and y the next one (one row when only one varies); every
//! combination of the other varied axes (netem, plant, profile, jitter, ...) gets its
//! own map. Cells that never ran are drawn as "not run"; repeats and seeds of a cell
//! are folded (converging, diverging, or mixed). A delay-only sweep also gets a
//! delay plot: predicted ρ against d with the observed fits.

use super::axes::{self, Num};
use super::boundary::{self, CellClass};
use super::RunResult;
use anyhow::Result;
use plot::{Category, LineChart, Marker, Overlay, Panel, RegionMap, Series};
use std::path::Path;

/// Map categories in [`CellClass`] order.
const CLASSES: [CellClass; 6] = [
    CellClass::Converging,
    CellClass::Diverging,
    CellClass::Mixed,
    CellClass::Undecided,
    CellClass::Failed,
    CellClass::NotRun,
];

fn categories() -> Vec<Category> {
    let rgb = [
        (80, 170, 90),
        (220, 90, 90),
        (160, 110, 200),
        (250, 215, 140),
        (170, 170, 170),
        (245, 245, 245),
    ];
    CLASSES
        .iter()
        .zip(rgb)
        .map(|(c, rgb)| Category {
            name: if *c == CellClass::NotRun {
                "not run".into()
            } else {
                format!("observed {}", c.name())
            },
            rgb,
        })
        .collect()
}

/// The Jury verdict of `t` with `x` set on `axis`: stable or not (None: no
/// prediction, e.g. an invalid config).
fn stable_at(t: &super::grid::RunSpec, axis: Num, x: f64) -> Option<bool> {
    let mut s = t.clone();
    axis.set(&mut s, x);
    let c = s.prediction_config().ok()?;
    let p = sim::predict::predict(&c, sim::plant::Axis::X).ok()?;
    Some(p.verdict == sim::stability::Verdict::Stable)
}

/// A delay axis gets every whole tick between its ends (up to 200), so that a list
/// like 1, 2, 5 draws 3 and 4 as "not run" instead of stretching its cells over them.
fn filled(axis: Num, v: Vec<f64>) -> Vec<f64> {
    match (axis, v.first(), v.last()) {
        (Num::Delay, Some(&a), Some(&b)) if b - a < 200.0 => {
            (a as u32..=b as u32).map(f64::from).collect()
        }
        _ => v,
    }
}

/// Writes the maps (and the delay plot); returns the summary lines.
pub fn write(out: &Path, rs: &[RunResult]) -> Result<Vec<String>> {
    let varied = axes::varied(rs.iter().map(|r| &r.spec));
    let nums: Vec<Num> = Num::ALL
        .into_iter()
        .filter(|n| varied.contains(&n.name()))
        .collect();
    let Some(&x) = nums.first() else {
        return Ok(by_value(rs, &varied));
    };
    let y = nums.get(1).copied();
    let mut skip = vec![x.name(), "seed", "repeat"];
    if let Some(y) = y {
        skip.push(y.name());
    }
    // Groups of the other varied axes, in the order they first ran.
    let mut groups: Vec<(String, Vec<&RunResult>)> = Vec::new();
    for r in rs {
        let key = axes::describe(&r.spec, &varied, &skip);
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push(r),
            None => groups.push((key, vec![r])),
        }
    }
    let mut lines = Vec::new();
    if nums.len() > 2 {
        lines.push(format!(
            "(maps over ({}, {}); the further numeric axes {} make one map each)",
            x.name(),
            y.map_or("", Num::name),
            nums[2..]
                .iter()
                .map(|n| n.name())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    const MAX_MAPS: usize = 50;
    for (gi, (key, g)) in groups.iter().enumerate() {
        let xs = filled(x, axes::distinct(g.iter().map(|r| x.get(&r.spec))));
        let ys = match y {
            Some(y) => filled(y, axes::distinct(g.iter().map(|r| y.get(&r.spec)))),
            None => vec![0.0],
        };
        let on_row = |r: &&&RunResult, yv: f64| y.is_none_or(|y| y.get(&r.spec) == yv);
        let mut cells = Vec::with_capacity(xs.len() * ys.len());
        let mut overlays = Vec::new();
        let half = |j: usize| -> (f64, f64) {
            if ys.len() == 1 {
                (ys[0] - 0.5, ys[0] + 0.5)
            } else {
                let lo = if j == 0 {
                    ys[1] - ys[0]
                } else {
                    ys[j] - ys[j - 1]
                };
                let hi = if j + 1 == ys.len() {
                    ys[j] - ys[j - 1]
                } else {
                    ys[j + 1] - ys[j]
                };
                (ys[j] - lo / 2.0, ys[j] + hi / 2.0)
            }
        };
        for (j, &yv) in ys.iter().enumerate() {
            let row: Vec<(f64, CellClass)> = xs
                .iter()
                .map(|&xv| {
                    let c = CellClass::fold(
                        g.iter()
                            .filter(|r| on_row(r, yv) && x.get(&r.spec) == xv)
                            .map(|r| r.observed.as_str()),
                    );
                    (xv, c)
                })
                .collect();
            cells.extend(
                row.iter()
                    .map(|(_, c)| CLASSES.iter().position(|k| k == c).unwrap_or(4) as u8),
            );
            let Some(t) = g.iter().find(|r| on_row(r, yv)) else {
                continue;
            };
            let stable = |v: f64| stable_at(&t.spec, x, v);
            let pred = boundary::predicted(&stable, xs[0], xs[xs.len() - 1], x == Num::Delay);
            let throughout = if pred.is_empty() { stable(xs[0]) } else { None };
            let obs = boundary::observed(&row);
            let (y0, y1) = half(j);
            for c in &pred {
                overlays.push(Overlay {
                    name: if overlays.is_empty() {
                        "predicted boundary (Jury)".into()
                    } else {
                        String::new()
                    },
                    points: vec![(c.at, y0), (c.at, y1)],
                    rgb: (0, 0, 0),
                });
            }
            let mut tag: Vec<String> = Vec::new();
            if !key.is_empty() {
                tag.push(key.clone());
            }
            if let Some(y) = y {
                tag.push(format!("{} = {yv}", y.name()));
            }
            lines.push(format!(
                "{}{}",
                if tag.is_empty() {
                    String::new()
                } else {
                    format!("{}: ", tag.join(", "))
                },
                boundary::statement(x.name(), &pred, &obs, &row, throughout)
            ));
        }
        if let Some(ya) = y {
            lines.extend(along_columns(g, key, x, ya, &xs, &ys));
        }
        if gi >= MAX_MAPS {
            continue;
        }
        let t = &g[0].spec;
        let mut markers = Vec::new();
        if let (Num::Be, Some((ke, be))) = (x, sim::design::thesis_pick(t.k, t.b)) {
            if g.iter().all(|r| r.spec.ke == ke) && be >= xs[0] && be <= xs[xs.len() - 1] {
                for (j, &yv) in ys.iter().enumerate() {
                    markers.push(Marker {
                        label: if j == 0 {
                            format!("thesis pick (Ke, be) = ({ke}, {be})")
                        } else {
                            String::new()
                        },
                        at: (be, yv),
                        rgb: (20, 40, 200),
                    });
                }
            }
        }
        let fixed: Vec<&str> = ["k", "b", "Ke", "be", "d"]
            .into_iter()
            .filter(|n| !varied.contains(n))
            .collect();
        let map = RegionMap {
            title: format!(
                "Observed over {}{}: {}, {}T = {} s, {}",
                x.name(),
                y.map_or(String::new(), |y| format!(" and {}", y.name())),
                axes::describe(t, &fixed, &[]),
                if key.is_empty() {
                    String::new()
                } else {
                    format!("{key}, ")
                },
                t.period,
                t.mode
            ),
            x_label: x.label().into(),
            y_label: y.map_or("(one row)", Num::label).into(),
            xs: xs.clone(),
            ys,
            cells,
            categories: categories(),
            overlays,
            markers,
        };
        let stem = if groups.len() == 1 {
            "map".to_string()
        } else {
            format!("map-{:02}", gi + 1)
        };
        for ext in ["png", "svg"] {
            map.write(&out.join(format!("{stem}.{ext}")))?;
        }
        lines.push(format!(
            "map: {stem}.png, {stem}.svg (observed over {}{}{}, predicted boundary on top)",
            x.name(),
            y.map_or(String::new(), |y| format!(" and {}", y.name())),
            if key.is_empty() {
                String::new()
            } else {
                format!("; {key}")
            }
        ));
        if x == Num::Delay && y.is_none() {
            let name = if groups.len() == 1 {
                "delay".to_string()
            } else {
                format!("delay-{:02}", gi + 1)
            };
            delay_plot(out, &name, g, &xs)?;
            lines.push(format!(
                "delay plot: {name}.png, {name}.svg (predicted ρ against d, observed fits)"
            ));
        }
    }
    if groups.len() > MAX_MAPS {
        lines.push(format!(
            "({} groups; maps drawn for the first {MAX_MAPS})",
            groups.len()
        ));
    }
    Ok(lines)
}

/// Without a numeric axis (only netem specs, plants, profiles, jitter, seeds or
/// repeats vary): one line per value of the varied axes, predicted beside observed.
fn by_value(rs: &[RunResult], varied: &[&'static str]) -> Vec<String> {
    let mut lines =
        vec!["no map and no boundary: none of be, d, Ke, k, b varies; per value:".into()];
    let mut seen: Vec<String> = Vec::new();
    for r in rs {
        let key = axes::describe(&r.spec, varied, &["seed", "repeat"]);
        if seen.contains(&key) {
            continue;
        }
        let same: Vec<&RunResult> = rs
            .iter()
            .filter(|q| axes::describe(&q.spec, varied, &["seed", "repeat"]) == key)
            .collect();
        let class = CellClass::fold(same.iter().map(|q| q.observed.as_str()));
        lines.push(format!(
            "  {}: predicted {} (rho {:.6}), observed {} ({} run{})",
            if key.is_empty() { "all runs" } else { &key },
            r.predicted,
            r.rho,
            class.name(),
            same.len(),
            if same.len() == 1 { "" } else { "s" }
        ));
        seen.push(key);
    }
    lines
}

/// The boundary statements along the y axis, one per x column (up to 12; beyond
/// that one line counting the columns that match).
fn along_columns(
    g: &[&RunResult],
    key: &str,
    x: Num,
    y: Num,
    xs: &[f64],
    ys: &[f64],
) -> Vec<String> {
    let mut each = Vec::new();
    let mut mismatched = Vec::new();
    for &xv in xs {
        let col: Vec<(f64, CellClass)> = ys
            .iter()
            .map(|&yv| {
                let c = CellClass::fold(
                    g.iter()
                        .filter(|r| x.get(&r.spec) == xv && y.get(&r.spec) == yv)
                        .map(|r| r.observed.as_str()),
                );
                (yv, c)
            })
            .collect();
        let Some(t) = g.iter().find(|r| x.get(&r.spec) == xv) else {
            continue;
        };
        let stable = |v: f64| stable_at(&t.spec, y, v);
        let pred = boundary::predicted(&stable, ys[0], ys[ys.len() - 1], y == Num::Delay);
        let throughout = if pred.is_empty() { stable(ys[0]) } else { None };
        let obs = boundary::observed(&col);
        if boundary::matches(&pred, &obs, &col, throughout) == Some(false) {
            mismatched.push(xv);
        }
        each.push(format!(
            "{}{} = {xv}, along {}: {}",
            if key.is_empty() {
                String::new()
            } else {
                format!("{key}, ")
            },
            x.name(),
            y.name(),
            boundary::statement(y.name(), &pred, &obs, &col, throughout)
        ));
    }
    if each.len() <= 12 {
        return each;
    }
    vec![format!(
        "{}along {}: the observed changes match the prediction in {} of {} {} columns{}",
        if key.is_empty() {
            String::new()
        } else {
            format!("{key}, ")
        },
        y.name(),
        each.len() - mismatched.len(),
        each.len(),
        x.name(),
        if mismatched.is_empty() {
            String::new()
        } else {
            format!(
                " (not at {} = {})",
                x.name(),
                mismatched
                    .iter()
                    .map(|v| v.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    )]
}

/// Predicted ρ at every whole delay of the range, and each run's observed fit.
fn delay_plot(out: &Path, name: &str, g: &[&RunResult], ds: &[f64]) -> Result<()> {
    let t = &g[0].spec;
    let (lo, hi) = (ds[0] as u32, ds[ds.len() - 1] as u32);
    let predicted: Vec<(f64, f64)> = (lo..=hi)
        .filter_map(|d| {
            let mut s = t.clone();
            s.delay = d;
            let c = s.prediction_config().ok()?;
            let p = sim::predict::predict(&c, sim::plant::Axis::X).ok()?;
            Some((f64::from(d), p.max_root_modulus))
        })
        .collect();
    let mut observed: Vec<(f64, f64)> = g
        .iter()
        .filter_map(|r| r.observed_rho.map(|o| (f64::from(r.spec.delay), o)))
        .collect();
    observed.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let mut series = vec![
        Series {
            name: "predicted ρ (Jury), per tick".into(),
            points: predicted,
        },
        Series {
            name: "ρ = 1 (stability limit)".into(),
            points: vec![(f64::from(lo), 1.0), (f64::from(hi), 1.0)],
        },
    ];
    if !observed.is_empty() {
        series.push(Series {
            name: "observed ρ (the check's fit), per tick".into(),
            points: observed,
        });
    }
    let chart = LineChart {
        title: format!(
            "Predicted and observed ρ against the delay: k = {} N/m, Ke = {} N/m, be = {} N·s/m",
            t.k, t.ke, t.be
        ),
        x_label: "delay d (ticks)".into(),
        panels: vec![Panel {
            y_label: "ρ per tick".into(),
            series,
        }],
    };
    for ext in ["png", "svg"] {
        chart.write(&out.join(format!("{name}.{ext}")))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_uneven_delay_list_keeps_its_gaps_as_cells() {
        // d = 1, 2, 5: rows 3 and 4 exist on the map (drawn "not run").
        assert_eq!(
            filled(Num::Delay, vec![1.0, 2.0, 5.0]),
            vec![1.0, 2.0, 3.0, 4.0, 5.0]
        );
        // Other axes keep the values that ran.
        assert_eq!(filled(Num::Be, vec![1.0, 2.0, 5.0]), vec![1.0, 2.0, 5.0]);
        let cells = [CellClass::fold(std::iter::empty())];
        assert_eq!(cells[0], CellClass::NotRun);
        assert_eq!(
            CLASSES.iter().position(|k| *k == CellClass::NotRun),
            Some(5)
        );
    }
}
