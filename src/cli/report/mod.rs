//! `hapticnet report RUN_DIR|SWEEP_DIR`: one self-contained HTML page (SVG inline,
//! no external resources) with the run's trajectories, delay and lateness
//! histograms, predicted poles, the stability map with the run marked, and the
//! check verdict; or, for a sweep, its map, confusion matrix and table.

mod html;

use anyhow::{Context, Result};
use clap::Args;
use html::Page;
use plot::{BarChart, Category, Marker, PoleMap, RegionMap};
use sim::netloop::record::UserRow;
use sim::netloop::LoopConfig;
use sim::plant::Axis;
use std::path::{Path, PathBuf};

/// Arguments of `report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// A run directory (manifest.json, user*.csv, server.csv) or a sweep directory
    /// (summary.json).
    pub dir: PathBuf,
    /// Output file (default DIR/report.html).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Lateness bin edges, µs.
const LATE_EDGES_US: [f64; 11] = [
    0.0, 10.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0, 10_000.0, 20_000.0,
];

fn lateness_chart(u1: &[UserRow], u2: &[UserRow]) -> BarChart {
    let mut counts = [0.0f64; LATE_EDGES_US.len()];
    for r in u1.iter().chain(u2) {
        let i = LATE_EDGES_US
            .iter()
            .rposition(|e| r.late_us >= *e)
            .unwrap_or(0);
        counts[i] += 1.0;
    }
    let label = |i: usize| {
        let f = |v: f64| {
            if v >= 1000.0 {
                format!("{}ms", v / 1000.0)
            } else {
                format!("{v}µs")
            }
        };
        match LATE_EDGES_US.get(i + 1) {
            Some(h) => format!("<{}", f(*h)),
            None => format!("≥{}", f(LATE_EDGES_US[i])),
        }
    };
    BarChart {
        title: "Lateness of tick starts against their deadlines (both users)".into(),
        x_label: "lateness".into(),
        y_label: "ticks".into(),
        bars: (0..counts.len()).map(|i| (label(i), counts[i])).collect(),
        log_y: true,
    }
}

fn delay_chart(o: &super::check::CheckOutcome) -> BarChart {
    // AgeKey sorts numerically (0, 1, 2, 10, none).
    let mut keys: Vec<super::check::AgeKey> = o
        .effective_delay
        .iter()
        .flat_map(|e| e.xj_age_ticks.keys().copied())
        .collect();
    keys.sort();
    keys.dedup();
    let mut bars = Vec::new();
    for k in &keys {
        for e in &o.effective_delay {
            bars.push((
                format!("u{} {k}", e.user),
                *e.xj_age_ticks.get(k).unwrap_or(&0) as f64,
            ));
        }
    }
    BarChart {
        title: "Effective delay: age of the remote velocity used, ticks (per user)".into(),
        x_label: "user and age in ticks".into(),
        y_label: "ticks".into(),
        bars,
        log_y: true,
    }
}

fn stability_map(cfg: &LoopConfig) -> Result<RegionMap> {
    let (ke, be) = (cfg.couplings[0].ke, cfg.couplings[0].be);
    let ke_max = (2.0 * ke).max(50.0);
    let be_max = (2.0 * be).max(5.0);
    let grid = sim::region::Grid::uniform(ke_max, ke_max / 200.0, be_max, be_max / 100.0);
    let mut t = cfg.clone();
    t.jitter = None;
    let d = sim::design::design(&t, Axis::X, &grid, 0.001, &|| {})?;
    let dd = cfg.delays[0];
    let names = [
        format!("not stable at d = {dd}"),
        format!("stable at d = {dd} only"),
        format!("stable at d = {} too", dd + 1),
        format!("stable at d = {} and ρ(d) ≤ 0.999", dd + 1),
    ];
    let rgb = [
        (235, 170, 170),
        (250, 215, 140),
        (180, 220, 180),
        (80, 170, 90),
    ];
    Ok(RegionMap {
        title: format!(
            "Stability map around this run (k = {} N/m, b = {} N·s/m, T = {} s)",
            cfg.ve.k, cfg.ve.b, cfg.period_s
        ),
        x_label: "Ke (N/m)".into(),
        y_label: "be (N·s/m)".into(),
        xs: grid.ke.clone(),
        ys: grid.be.clone(),
        cells: d.classes.iter().map(|c| *c as u8).collect(),
        categories: names
            .into_iter()
            .zip(rgb)
            .map(|(name, rgb)| Category { name, rgb })
            .collect(),
        overlays: vec![],
        markers: vec![Marker {
            label: format!("this run ({ke}, {be})"),
            at: (ke, be),
            rgb: (20, 40, 200),
        }],
    })
}

fn run_report(dir: &Path) -> Result<String> {
    let o = super::check::check_dir(dir, 1e-12)?;
    let man: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("manifest.json")).context("manifest.json")?,
    )?;
    let cfg: LoopConfig =
        serde_json::from_value(man["config"].clone()).context("manifest config")?;
    let u1 =
        recorder::read_rows(&dir.join("user1.csv"), UserRow::parse).map_err(anyhow::Error::msg)?;
    let u2 =
        recorder::read_rows(&dir.join("user2.csv"), UserRow::parse).map_err(anyhow::Error::msg)?;
    let pcfg = cfg.prediction_config();
    let p = sim::predict::predict(&pcfg, Axis::X)?;
    let mut page = Page::new(&format!("hapticnet run report: {}", dir.display()));
    page.section("Check verdict");
    page.pre(&o.summary);
    page.para(&format!(
        "Mode {}, T = {} s, k = {} N/m, b = {} N·s/m, Ke = {} N/m, be = {} N·s/m, d = {} ticks, {} ticks recorded.",
        man["mode"].as_str().unwrap_or("?"),
        cfg.period_s,
        cfg.ve.k,
        cfg.ve.b,
        cfg.couplings[0].ke,
        cfg.couplings[0].be,
        cfg.delays[0],
        u1.len()
    ));
    page.section("Force and velocity of both users");
    page.svg(
        &super::run_plot::chart(&u1, &u2, 0, p.c1_steady_state, "C and X against time")
            .svg_string()?,
    );
    page.section("Effective delay");
    page.svg(&delay_chart(&o).svg_string()?);
    page.section("Lateness");
    page.svg(&lateness_chart(&u1, &u2).svg_string()?);
    page.section("Predicted closed-loop poles");
    page.para(&format!(
        "{} roots of the characteristic polynomial; ρ = {:.8}, verdict {} (Jury).",
        p.roots.len(),
        p.max_root_modulus,
        p.verdict
    ));
    page.svg(
        &PoleMap {
            title: format!(
                "Poles at d = {} (ρ = {:.6})",
                pcfg.delays[0], p.max_root_modulus
            ),
            poles: p.roots.iter().map(|r| (r[0], r[1])).collect(),
        }
        .svg_string()?,
    );
    page.section("Stability map with this run marked");
    page.svg(&stability_map(&pcfg)?.svg_string()?);
    Ok(page.finish())
}

fn sweep_report(dir: &Path) -> Result<String> {
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json")).context("summary.json")?,
    )?;
    let mut page = Page::new(&format!("hapticnet sweep report: {}", dir.display()));
    page.section("Summary and confusion matrix");
    let lines: Vec<String> = s["report"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|l| l.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    page.pre(&lines.join("\n"));
    if let Ok(svg) = std::fs::read_to_string(dir.join("map.svg")) {
        page.section("Observed stability with the predicted boundary");
        page.svg(&svg);
    }
    page.section("Runs");
    let mut rows = Vec::new();
    for r in s["results"].as_array().into_iter().flatten() {
        let sp = &r["spec"];
        rows.push(vec![
            sp["index"].to_string(),
            sp["k"].to_string(),
            sp["b"].to_string(),
            sp["ke"].to_string(),
            sp["be"].to_string(),
            sp["delay"].to_string(),
            sp["tick_jitter"].as_str().unwrap_or("").to_string(),
            sp["netem_up"].as_str().unwrap_or("").to_string(),
            r["predicted"].as_str().unwrap_or("").to_string(),
            r["rho"]
                .as_f64()
                .map_or(String::new(), |x| format!("{x:.6}")),
            r["observed"].as_str().unwrap_or("").to_string(),
            r["agree"]
                .as_bool()
                .map_or("–".into(), |a| if a { "yes".into() } else { "NO".into() }),
            r["dir"].as_str().unwrap_or("").to_string(),
        ]);
    }
    page.table(
        &[
            "#",
            "k",
            "b",
            "Ke",
            "be",
            "d",
            "jitter",
            "netem up",
            "predicted",
            "ρ",
            "observed",
            "agree",
            "run",
        ],
        &rows,
    );
    Ok(page.finish())
}

/// Runs `report`.
pub fn run(a: &ReportArgs) -> Result<std::process::ExitCode> {
    let html = if a.dir.join("summary.json").is_file() {
        sweep_report(&a.dir)?
    } else if a.dir.join("manifest.json").is_file() {
        run_report(&a.dir)?
    } else {
        anyhow::bail!(
            "{}: neither a run directory (manifest.json) nor a sweep directory (summary.json)",
            a.dir.display()
        );
    };
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("report.html"));
    std::fs::write(&out, html).with_context(|| format!("write {}", out.display()))?;
    println!("wrote {}", out.display());
    Ok(std::process::ExitCode::SUCCESS)
}
