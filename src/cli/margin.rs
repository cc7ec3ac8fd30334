//! `hapticnet margin`: the largest cross-path delay at which a coupling is still
//! stable, with ρ on both sides of it (search rules: `sim::design::delay_margin`).

use super::delay_args::DelayArgs;
use anyhow::{Context, Result};
use clap::Args;
use sim::design::{delay_margin, DelayMargin};
use sim::lti::max_modulus;
use sim::netloop::charpoly::char_poly;
use sim::netloop::config::MAX_DELAY_TICKS;
use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};

/// Arguments of `margin`.
#[derive(Debug, Args)]
pub struct MarginArgs {
    /// The loop and its coupling (the shared loop flags; without --ke/--be the
    /// coupling `run` designs). The delay is what is searched: --from/--to, not
    /// --delay.
    #[command(flatten)]
    pub loop_args: super::loop_args::LoopArgs,
    /// First delay searched, ticks.
    #[arg(long, default_value_t = 1)]
    pub from: usize,
    /// Last delay searched, ticks (at most 1000).
    #[arg(long, default_value_t = MAX_DELAY_TICKS)]
    pub to: usize,
    /// Go on past the first unstable delay to --to and list delays stable again.
    #[arg(long)]
    pub scan_all: bool,
    #[command(flatten)]
    pub delay_args: DelayArgs,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    pub json: bool,
}

/// ρ at cross-path delay `d` (companion-matrix roots).
fn rho_at(template: &LoopConfig, axis: Axis, d: usize) -> Result<f64> {
    let c = sim::design::delay_margin::with_cross_delay(template, d);
    Ok(max_modulus(&char_poly(&c, axis)?.roots()))
}

/// Runs `margin`.
pub fn run(a: &MarginArgs) -> Result<std::process::ExitCode> {
    anyhow::ensure!(
        a.loop_args.plant_loop.delay.is_none() && a.loop_args.plant_loop.delay2.is_none(),
        "margin searches the delay: give --from/--to, not --delay/--delay2"
    );
    let p = a.loop_args.resolve()?;
    anyhow::ensure!(
        p.scheme == sim::netloop::scheme::Scheme::Raw,
        "margin searches the raw loop's delay margin; for --scheme {} use `predict --delay D`",
        p.scheme.name()
    );
    if let super::loop_args::CouplingSource::Designed(note) = &p.coupling_source {
        if !a.json {
            println!("{note}");
        }
    }
    let plant = PlantSpec::parse(&p.plant).context("--plant")?;
    let axis = a.delay_args.axis_for(&plant)?;
    let mut template = LoopConfig::symmetric(plant, p.period, a.from, p.ke, p.be, p.k, p.b, p.ks);
    template.validate().context("invalid loop parameters")?;
    a.delay_args.apply(&mut template)?;
    let covered = if template.has_force_path_delay() {
        format!(
            "the base delay d of the cross path; uplink {:?} and downlink {:?} ticks fixed, so the cross path is d + u_j + w_i",
            template.uplink, template.downlink
        )
    } else {
        "the cross-path delay d of both directions (force path undelayed)".to_string()
    };
    let m: DelayMargin = delay_margin(&template, axis, a.from, a.to, a.scan_all)?;
    let rho_last = m
        .largest_stable
        .map(|d| rho_at(&template, axis, d))
        .transpose()?;
    let rho_first = m
        .first_unstable
        .map(|(d, _)| rho_at(&template, axis, d))
        .transpose()?;
    let ms = |d: usize| d as f64 * p.period * 1e3;
    if a.json {
        let j = serde_json::json!({
            "plant": p.plant, "axis": axis.suffix(), "period_s": p.period, "k": p.k, "b": p.b,
            "ke": p.ke, "be": p.be, "ks": p.ks,
            "delays_covered": covered, "uplink_ticks": template.uplink, "downlink_ticks": template.downlink,
            "search": m,
            "largest_stable_ms": m.largest_stable.map(ms),
            "rho_at_largest_stable": rho_last,
            "first_unstable_ms": m.first_unstable.map(|(d, _)| ms(d)),
            "rho_at_first_unstable": rho_first,
        });
        println!("{}", serde_json::to_string_pretty(&j)?);
        return Ok(std::process::ExitCode::SUCCESS);
    }
    println!(
        "{} axis {}, T = {} s, k = {} N/m, b = {} N·s/m, Ke = {} N/m, be = {} N·s/m; d searched over {}..={} ticks: {covered}",
        p.plant, axis.suffix(), p.period, p.k, p.b, p.ke, p.be, m.from, m.to
    );
    match m.largest_stable {
        Some(n) => println!(
            "largest stable delay: {n} ticks = {:.3} ms (stable at every d in {}..={n}), rho = {:.8}",
            ms(n),
            m.from,
            rho_last.unwrap_or(f64::NAN)
        ),
        None => println!("not stable at d = {}: no delay margin", m.from),
    }
    match m.first_unstable {
        Some((d, v)) => println!(
            "first non-stable delay: {d} ticks = {:.3} ms ({v}), rho = {:.8}",
            ms(d),
            rho_first.unwrap_or(f64::NAN)
        ),
        None => println!(
            "stable at every delay up to {} ticks (the search bound)",
            m.to
        ),
    }
    if m.scanned_all {
        if m.stable_again.is_empty() {
            println!(
                "no delay after the first non-stable one is stable again (up to {})",
                m.to
            );
        } else {
            println!("stable again at d = {:?}", m.stable_again);
        }
    } else {
        println!("(search stops at the first non-stable delay; --scan-all judges every delay up to --to)");
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// The note `run` prints after its design: the grid it settled on (and whether an
/// edge binds) and the designed coupling's delay margin.
pub fn design_note(template: &LoopConfig, w: &sim::design::WidenedRecommendation) -> String {
    let mut c = template.clone();
    c.couplings = [sim::netloop::Coupling {
        ke: w.pick.ke,
        be: w.pick.be,
    }; 2];
    let grid = format!(
        "; grid Ke <= {} N/m, be <= {} N·s/m{}",
        w.grid_top.0,
        w.grid_top.1,
        match &w.binding_edge {
            Some(e) => format!(" (widened {}x, still binding at the top of {e})", w.widened),
            None if w.widened > 0 =>
                format!(" (widened {}x until the optimum was inside)", w.widened),
            None => String::new(),
        }
    );
    let axis = Axis::X;
    let margin = match delay_margin(&c, axis, 1, MAX_DELAY_TICKS, false) {
        Ok(m) => match (m.largest_stable, m.first_unstable) {
            (Some(n), Some((f, _))) => format!(
                "; delay margin {n} ticks = {:.1} ms (unstable from {f})",
                n as f64 * template.period_s * 1e3
            ),
            (Some(n), None) => format!("; stable at every delay up to {n} ticks"),
            (None, _) => "; no delay margin".into(),
        },
        Err(e) => format!("; delay margin not computed: {e}"),
    };
    grid + &margin
}
