//! The figures the seed text lacks: 3-6..3-8 (passivity regions), 4-4..4-8 (Jury
//! regions) and 5-1..5-19 (step responses), as PNG and SVG.

use super::Section;
use anyhow::Result;
use plot::{Category, LineChart, Panel, RegionMap, Series};
use sim::netloop::LoopConfig;
use sim::passivity::{region_map, FrequencyGrid, RegionAxes, TwoPort, TwoPortOptions};
use sim::plant::{Axis, PlantSpec};
use sim::region::{jury_map, thesis_grid, Grid};
use sim::stability::Verdict;
use std::path::Path;

fn both(
    dir: &Path,
    name: &str,
    write: impl Fn(&Path) -> Result<(), plot::PlotError>,
) -> Result<String> {
    for ext in ["png", "svg"] {
        write(&dir.join(format!("{name}.{ext}")))?;
    }
    Ok(format!(
        "![{name}](figures/{name}.png) ([SVG](figures/{name}.svg))"
    ))
}

fn spring(k: f64, b: f64) -> LoopConfig {
    LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), 0.01, 1, 1.0, 17.0, k, b, 1.0)
}

/// Green shades from light to dark for `n` ordered categories after a red "none".
fn ladder(n: usize) -> Vec<(u8, u8, u8)> {
    let mut v = vec![(235, 170, 170)];
    for i in 0..n {
        let f = (i + 1) as f64 / n as f64;
        v.push((
            (200.0 - 160.0 * f) as u8,
            (235.0 - 95.0 * f) as u8,
            (200.0 - 150.0 * f) as u8,
        ));
    }
    v
}

fn passivity_figures(dir: &Path, body: &mut Vec<String>) -> Result<()> {
    for (fig, axis) in [("3-6", Axis::X), ("3-7", Axis::Y), ("3-8", Axis::Z)] {
        let tp = TwoPort::from_plant(&PlantSpec::Thesis(axis), axis, TwoPortOptions::THESIS)?;
        let axes = RegionAxes::thesis_figure(axis);
        let coarse = region_map(&tp, &FrequencyGrid::thesis_coarse(), &axes)?;
        let fine = region_map(&tp, &FrequencyGrid::fine(), &axes)?;
        let (nk, nb) = (coarse.ke_n_per_m.len(), coarse.be_n_s_per_m.len());
        let mut cells = vec![0u8; nk * nb];
        for j in 0..nb {
            for i in 0..nk {
                let k = coarse.index(i, j);
                cells[j * nk + i] = if fine.passive(k) {
                    2
                } else if coarse.passive(k) {
                    1
                } else {
                    0
                };
            }
        }
        let map = RegionMap {
            title: format!("Figure {fig}: passivity (3-37), {axis:?} axis, T = 0.01 s, d = 1"),
            x_label: "Ke (N/m)".into(),
            y_label: "be (N·s/m)".into(),
            xs: coarse.ke_n_per_m.clone(),
            ys: coarse.be_n_s_per_m.clone(),
            cells,
            categories: vec![
                Category {
                    name: "fails".into(),
                    rgb: (235, 170, 170),
                },
                Category {
                    name: "passes the thesis grid only (ω ≥ 0.1π)".into(),
                    rgb: (250, 215, 140),
                },
                Category {
                    name: "passes the fine grid (ω ≥ 1e-6)".into(),
                    rgb: (80, 170, 90),
                },
            ],
            overlays: vec![],
            markers: vec![],
        };
        let link = both(dir, &format!("figure_{fig}"), |p| map.write(p))?;
        body.push(format!(
            "**Figure {fig}** ({axis:?} axis): {} points pass on the thesis grid, {} on the fine grid. {link}\n",
            coarse.pass_count, fine.pass_count
        ));
    }
    Ok(())
}

fn nested_map(
    title: String,
    grid: &Grid,
    configs: &[(String, LoopConfig)],
    count_mode: bool,
) -> Result<RegionMap> {
    let maps: Vec<_> = configs
        .iter()
        .map(|(_, c)| jury_map(c, Axis::X, grid, 1.0, &|| {}))
        .collect::<Result<_, _>>()?;
    let n = grid.len();
    let mut cells = vec![0u8; n];
    for (p, cell) in cells.iter_mut().enumerate() {
        let stable = |m: &sim::region::JuryMap| m.verdicts[p] == Verdict::Stable;
        *cell = if count_mode {
            maps.iter().filter(|m| stable(m)).count() as u8
        } else {
            maps.iter().take_while(|m| stable(m)).count() as u8
        };
    }
    let colours = ladder(configs.len());
    let categories = (0..=configs.len())
        .map(|c| Category {
            name: if count_mode {
                format!("stable for {c} of {}", configs.len())
            } else if c == 0 {
                format!("unstable at {}", configs[0].0)
            } else {
                format!("stable up to {}", configs[c - 1].0)
            },
            rgb: colours[c],
        })
        .collect();
    Ok(RegionMap {
        title,
        x_label: "Ke (N/m)".into(),
        y_label: "be (N·s/m)".into(),
        xs: grid.ke.clone(),
        ys: grid.be.clone(),
        cells,
        categories,
        overlays: vec![],
        markers: vec![],
    })
}

fn jury_figures(dir: &Path, body: &mut Vec<String>) -> Result<()> {
    let g = thesis_grid();
    let m44 = nested_map(
        "Figure 4-4: Jury stability, x axis, spring k = 1 N/m, T = 0.01 s, d = 1".into(),
        &g,
        &[("k = 1".into(), spring(1.0, 0.0))],
        false,
    )?;
    body.push(format!(
        "**Figure 4-4**: {}\n",
        both(dir, "figure_4-4", |p| m44.write(p))?
    ));
    let ks = [1.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 43.0];
    let cfgs: Vec<_> = ks
        .iter()
        .map(|&k| (format!("k = {k}"), spring(k, 0.0)))
        .collect();
    let m45 = nested_map(
        "Figure 4-5: Jury regions for k = 1..43 N/m (nested: stiffer VE, smaller region)".into(),
        &g,
        &cfgs,
        false,
    )?;
    body.push(format!(
        "**Figure 4-5** (each colour: stable for every k up to the one named): {}\n",
        both(dir, "figure_4-5", |p| m45.write(p))?
    ));
    let bs = [0.05, 0.5, 1.0, 5.0, 20.0, 30.0];
    for (fig, k) in [("4-6", 0.05), ("4-7", 1.0), ("4-8", 30.0)] {
        let cfgs: Vec<_> = bs
            .iter()
            .map(|&b| (format!("b = {b}"), spring(k, b)))
            .collect();
        let m = nested_map(
            format!("Figure {fig}: Jury stability, k = {k} N/m, b = 0.05..30 N·s/m"),
            &g,
            &cfgs,
            true,
        )?;
        body.push(format!(
            "**Figure {fig}** (colour: for how many of b = 0.05, 0.5, 1, 5, 20, 30 N·s/m the point is stable): {}\n",
            both(dir, &format!("figure_{fig}"), |p| m.write(p))?
        ));
    }
    Ok(())
}

fn transient_figures(dir: &Path, body: &mut Vec<String>) -> Result<()> {
    for f in sim::transient::figures::figures_5()? {
        let chart = LineChart {
            title: format!("Figure {}: {}", f.id, f.title),
            x_label: f.x_label.to_string(),
            panels: vec![Panel {
                y_label: f.y_label.to_string(),
                series: f
                    .series
                    .iter()
                    .map(|s| Series {
                        name: s.name.clone(),
                        points: s
                            .t_s
                            .iter()
                            .copied()
                            .zip(s.values.iter().copied())
                            .collect(),
                    })
                    .collect(),
            }],
        };
        let link = both(dir, &format!("figure_{}", f.id), |p| chart.write(p))?;
        body.push(format!(
            "**Figure {}** — {}. {} {link}\n",
            f.id, f.title, f.note
        ));
    }
    Ok(())
}

/// Every figure section.
pub(crate) fn all(dir: &Path) -> Result<Vec<Section>> {
    let mut p = Vec::new();
    passivity_figures(dir, &mut p)?;
    let mut j = Vec::new();
    jury_figures(dir, &mut j)?;
    let mut t = Vec::new();
    transient_figures(dir, &mut t)?;
    Ok(vec![
        Section {
            title: "Figures 3-6..3-8: passivity regions".into(),
            body: p,
        },
        Section {
            title: "Figures 4-4..4-8: Jury stability regions".into(),
            body: j,
        },
        Section {
            title: "Figures 5-1..5-19: step responses".into(),
            body: t,
        },
    ])
}
