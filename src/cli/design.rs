//! `hapticnet design`: stability region maps over (Ke, be) with explicit margins,
//! the recommended coupling, and the thesis's own pick beside it.

use anyhow::{bail, Context, Result};
use clap::Args;
use plot::{Category, Marker, RegionMap};
use sim::design::{
    design, design_work_units, evaluate, thesis_pick, Design, PointClass, PointReport,
};
use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};
use sim::region::Grid;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `design`.
#[derive(Debug, Args)]
pub struct DesignArgs {
    /// The loop to design a coupling for (the shared loop flags, defaults and
    /// presets; the coupling is what is designed).
    #[command(flatten)]
    pub plant_loop: super::loop_args::PlantLoopArgs,
    /// Damping margin ε: every pole inside radius 1 − ε at delay d.
    #[arg(long, default_value_t = 0.001)]
    pub epsilon: f64,
    /// Grid: `thesis` (Ke 0..1400 step 1 × be 0..25 step 0.1) or
    /// `KEMAX:KESTEP:BEMAX:BESTEP`.
    #[arg(long, default_value = "thesis")]
    pub grid: String,
    /// Output directory for map.png, map.svg, map.csv, margin.png, margin.svg,
    /// margin.csv, design.json.
    #[arg(long, default_value = "design")]
    pub out: PathBuf,
    /// Delay-margin map: points per axis of the (Ke, be) subgrid it is computed on.
    #[arg(long, default_value_t = 41)]
    pub margin_points: usize,
    /// Delay-margin map: the largest delay searched per point, ticks.
    #[arg(long, default_value_t = 100)]
    pub margin_to: usize,
    #[command(flatten)]
    pub delay_args: super::delay_args::DelayArgs,
}

/// Parses `--grid`.
pub fn parse_grid(s: &str) -> Result<Grid> {
    if s == "thesis" {
        return Ok(sim::region::thesis_grid());
    }
    let v: Vec<f64> = s
        .split(':')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--grid '{s}': expected thesis or KEMAX:KESTEP:BEMAX:BESTEP"))?;
    if v.len() != 4 || v.iter().any(|x| !x.is_finite() || *x <= 0.0) {
        bail!("--grid '{s}': four positive numbers KEMAX:KESTEP:BEMAX:BESTEP");
    }
    let points = (v[0] / v[1] + 1.0) * (v[2] / v[3] + 1.0);
    if points > 5e7 {
        bail!("--grid '{s}': {points:.0} points is more than 5e7");
    }
    Ok(Grid::uniform(v[0], v[1], v[2], v[3]))
}

const COLOURS: [(u8, u8, u8); 4] = [
    (235, 170, 170),
    (250, 215, 140),
    (180, 220, 180),
    (80, 170, 90),
];

fn class_name(c: PointClass, d: usize, eps: f64) -> String {
    match c {
        PointClass::UnstableAtD => format!("not stable at d = {d}"),
        PointClass::StableAtDOnly => format!("stable at d = {d} only"),
        PointClass::StableWithDelayMargin => format!("stable at d = {} too", d + 1),
        PointClass::AllMargins => format!("stable at d = {} and ρ(d) ≤ {}", d + 1, 1.0 - eps),
    }
}

fn describe(p: &PointReport, d: usize) -> String {
    format!(
        "Ke = {} N/m, be = {} N·s/m: {} at d = {d} (rho = {:.6}), {} at d = {} (rho = {:.6}); stable up to {}",
        p.ke,
        p.be,
        p.verdict_d,
        p.rho_d,
        p.verdict_d_plus_1,
        d + 1,
        p.rho_d_plus_1,
        match p.max_stable_delay {
            Some(m) if m >= sim::design::margins::MAX_DELAY_SEARCH => format!("at least {m} ticks"),
            Some(m) => format!("{m} ticks of delay"),
            None => "no delay (unstable at d)".into(),
        }
    )
}

fn write_csv(path: &Path, d: &Design) -> Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("create {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(w, "ke,be,class")?;
    let nk = d.grid.ke.len();
    for (n, c) in d.classes.iter().enumerate() {
        let name = serde_json::to_value(c)?;
        writeln!(
            w,
            "{},{},{}",
            d.grid.ke[n % nk],
            d.grid.be[n / nk],
            name.as_str().unwrap_or("")
        )?;
    }
    w.flush()?;
    Ok(())
}

/// Evenly spaced indices `0..len` (at most `n`, first and last included).
fn subsample(len: usize, n: usize) -> Vec<usize> {
    if len <= n.max(2) {
        return (0..len).collect();
    }
    let mut v: Vec<usize> = (0..n).map(|i| i * (len - 1) / (n - 1)).collect();
    v.dedup();
    v
}

/// Margin classes: none, then bins of the largest stable delay.
const MARGIN_BINS: [(usize, usize); 7] = [
    (1, 1),
    (2, 4),
    (5, 9),
    (10, 24),
    (25, 49),
    (50, 99),
    (100, usize::MAX),
];

fn margin_class(m: Option<usize>) -> u8 {
    match m {
        None => 0,
        Some(n) => {
            1 + MARGIN_BINS
                .iter()
                .position(|&(lo, hi)| (lo..=hi).contains(&n))
                .unwrap_or(0) as u8
        }
    }
}

/// The delay-margin map over a subgrid of `grid`: margin.csv, margin.png, margin.svg.
/// Returns the JSON summary for design.json.
fn write_margin_map(
    a: &DesignArgs,
    p: &super::loop_args::LoopParams,
    template: &LoopConfig,
    axis: Axis,
    grid: &Grid,
) -> Result<serde_json::Value> {
    anyhow::ensure!(a.margin_points >= 2, "--margin-points must be at least 2");
    let to = a.margin_to.clamp(1, sim::netloop::config::MAX_DELAY_TICKS);
    let ke: Vec<f64> = subsample(grid.ke.len(), a.margin_points)
        .into_iter()
        .map(|i| grid.ke[i])
        .collect();
    let be: Vec<f64> = subsample(grid.be.len(), a.margin_points)
        .into_iter()
        .map(|i| grid.be[i])
        .collect();
    let t0 = std::time::Instant::now();
    let m = sim::design::margin_map(template, axis, &ke, &be, to)?;
    let f = std::fs::File::create(a.out.join("margin.csv")).context("create margin.csv")?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(w, "ke,be,largest_stable_delay_ticks,searched_to_ticks")?;
    for (n, v) in m.iter().enumerate() {
        let cell = v.map_or(String::new(), |d| d.to_string());
        writeln!(w, "{},{},{cell},{to}", ke[n % ke.len()], be[n / ke.len()])?;
    }
    w.flush()?;
    let mut categories = vec![Category {
        name: "not stable at d = 1".into(),
        rgb: (235, 170, 170),
    }];
    let shades = [
        (250, 215, 140),
        (230, 230, 150),
        (200, 225, 160),
        (160, 210, 160),
        (110, 190, 120),
        (60, 160, 90),
        (20, 110, 60),
    ];
    for (&(lo, hi), rgb) in MARGIN_BINS.iter().zip(shades) {
        let name = match (lo, hi) {
            (l, h) if l == h => format!("margin {l} tick"),
            (l, usize::MAX) => format!("margin >= {l} ticks"),
            (l, h) => format!("margin {l}-{h} ticks"),
        };
        categories.push(Category { name, rgb });
    }
    let map = RegionMap {
        title: format!(
            "delay margin (ticks, cross path, searched to {to}): {} k = {} N/m, b = {} N·s/m, T = {} s",
            p.plant, p.k, p.b, p.period
        ),
        x_label: "Ke (N/m)".into(),
        y_label: "be (N·s/m)".into(),
        xs: ke.clone(),
        ys: be.clone(),
        cells: m.iter().map(|v| margin_class(*v)).collect(),
        categories,
        overlays: vec![],
        markers: vec![],
    };
    for f in ["margin.png", "margin.svg"] {
        map.write(&a.out.join(f))?;
    }
    let best = m
        .iter()
        .enumerate()
        .filter_map(|(n, v)| v.map(|d| (d, n)))
        .max_by_key(|&(d, n)| (d, std::cmp::Reverse(n)));
    println!(
        "delay-margin map: {} x {} points, searched to {to} ticks, in {:.2} s; largest margin {}",
        ke.len(),
        be.len(),
        t0.elapsed().as_secs_f64(),
        match best {
            Some((d, n)) => format!(
                "{d} ticks at Ke = {} N/m, be = {} N·s/m",
                ke[n % ke.len()],
                be[n / ke.len()]
            ),
            None => "none (no point stable at d = 1)".into(),
        }
    );
    Ok(serde_json::json!({
        "ke_points": ke.len(), "be_points": be.len(), "searched_to_ticks": to,
        "delays_covered": "cross-path delay d of both directions, every d from 1",
        "largest_margin_ticks": best.map(|b| b.0),
    }))
}

/// Runs `design`.
pub fn run(a: &DesignArgs) -> Result<std::process::ExitCode> {
    let p = a.plant_loop.resolve_without_coupling();
    anyhow::ensure!(
        p.delay2.is_none(),
        "--delay2: design designs one coupling for both users at one cross delay"
    );
    let plant = PlantSpec::parse(&p.plant).context("--plant")?;
    let axis = a.delay_args.axis_for(&plant)?;
    anyhow::ensure!(
        a.epsilon.is_finite() && a.epsilon > 0.0 && a.epsilon < 1.0,
        "--epsilon must be in (0, 1)"
    );
    let mut template = LoopConfig::symmetric(plant, p.period, p.delay, 1.0, 0.0, p.k, p.b, p.ks);
    template.validate().context("invalid loop parameters")?;
    a.delay_args.apply(&mut template)?;
    if template.has_force_path_delay() {
        println!(
            "designing for uplink {:?} and downlink {:?} ticks: cross paths {:?} ticks; d + 1 and the margins vary the base delay d",
            template.uplink,
            template.downlink,
            template.cross_delays()
        );
    }
    let grid = parse_grid(&a.grid)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("create {}", a.out.display()))?;
    let bar = indicatif::ProgressBar::new(design_work_units(&grid));
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} maps [{bar:40}] {percent}% eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let t0 = std::time::Instant::now();
    let d = design(&template, axis, &grid, a.epsilon, &|| bar.inc(1))?;
    bar.finish_and_clear();
    println!(
        "{} on axis {axis:?}, T = {} s, k = {} N/m, b = {} N·s/m, d = {}: {} grid points in {:.2} s",
        p.plant,
        p.period,
        p.k,
        p.b,
        p.delay,
        grid.len(),
        t0.elapsed().as_secs_f64()
    );
    let labels = [
        PointClass::UnstableAtD,
        PointClass::StableAtDOnly,
        PointClass::StableWithDelayMargin,
        PointClass::AllMargins,
    ];
    for (c, n) in labels.iter().zip(d.counts) {
        println!("  {:>9} points {}", n, class_name(*c, d.delay, d.epsilon));
    }
    let mut markers = Vec::new();
    match &d.recommended {
        Some(r) => {
            println!("recommended: {}", describe(r, d.delay));
            println!(
                "  margins: delay {} tick(s) beyond d, damping 1 - rho = {:.3e} (required {}), time constant {:.3} s{}",
                r.max_stable_delay.unwrap_or(d.delay) - d.delay,
                1.0 - r.rho_d,
                d.epsilon,
                p.period / -r.rho_d.ln(),
                if d.recommended_on_grid_edge {
                    "; on the grid's edge: a larger grid may do better"
                } else {
                    ""
                }
            );
            markers.push(Marker {
                label: format!("recommended ({}, {})", r.ke, r.be),
                at: (r.ke, r.be),
                rgb: (20, 40, 200),
            });
        }
        None => println!("recommended: none — no grid point meets every margin"),
    }
    let thesis = thesis_pick(p.k, p.b).and_then(|(ke, be)| evaluate(&template, axis, ke, be));
    if let Some(t) = &thesis {
        println!("thesis pick: {}", describe(t, d.delay));
        if t.verdict_d == sim::stability::Verdict::Stable
            && t.verdict_d_plus_1 != sim::stability::Verdict::Stable
        {
            println!(
                "  the thesis's pick sits on its boundary: stable at d = {} but not at d = {}",
                d.delay,
                d.delay + 1
            );
        }
        markers.push(Marker {
            label: format!("thesis ({}, {})", t.ke, t.be),
            at: (t.ke, t.be),
            rgb: (0, 0, 0),
        });
    }
    let map = RegionMap {
        title: format!(
            "{} k = {} N/m, b = {} N·s/m, T = {} s, d = {}",
            p.plant, p.k, p.b, p.period, p.delay
        ),
        x_label: "Ke (N/m)".into(),
        y_label: "be (N·s/m)".into(),
        xs: grid.ke.clone(),
        ys: grid.be.clone(),
        cells: d.classes.iter().map(|c| *c as u8).collect(),
        categories: labels
            .iter()
            .zip(COLOURS)
            .map(|(c, rgb)| Category {
                name: class_name(*c, d.delay, d.epsilon),
                rgb,
            })
            .collect(),
        overlays: vec![],
        markers,
    };
    for f in ["map.png", "map.svg"] {
        map.write(&a.out.join(f))?;
    }
    write_csv(&a.out.join("map.csv"), &d)?;
    let margin_json = write_margin_map(a, &p, &template, axis, &grid)?;
    let json = serde_json::json!({
        "plant": p.plant, "axis": format!("{axis:?}"), "period_s": p.period, "k": p.k, "b": p.b,
        "ks": p.ks, "delay": p.delay, "epsilon": a.epsilon,
        "uplink_ticks": template.uplink, "downlink_ticks": template.downlink,
        "grid": {"ke_min": grid.ke.first(), "ke_max": grid.ke.last(), "ke_points": grid.ke.len(),
                 "be_min": grid.be.first(), "be_max": grid.be.last(), "be_points": grid.be.len()},
        "counts": {"unstable_at_d": d.counts[0], "stable_at_d_only": d.counts[1],
                   "stable_with_delay_margin": d.counts[2], "all_margins": d.counts[3]},
        "recommended": d.recommended, "recommended_on_grid_edge": d.recommended_on_grid_edge,
        "thesis_pick": thesis, "delay_margin_map": margin_json,
    });
    std::fs::write(
        a.out.join("design.json"),
        serde_json::to_string_pretty(&json)?,
    )?;
    println!(
        "wrote {}/{{map.png,map.svg,map.csv,margin.png,margin.svg,margin.csv,design.json}}",
        a.out.display()
    );
    Ok(std::process::ExitCode::SUCCESS)
}
