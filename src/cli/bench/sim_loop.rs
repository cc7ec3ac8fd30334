//! Offline two-user loop throughput (ticks/s on one core) against a hand-inlined
//! loop of the same arithmetic (x axis only, fixed-size arrays, no rows): the
//! floor of what the per-tick code can cost. The baseline's trajectory is checked
//! bit for bit against `LoopState::step` before it is timed.

use super::{Better, Ctx, Figure};
use anyhow::{Context, Result};
use sim::netloop::floor::InlinedLoop;
use sim::netloop::offline::TickOutput;
use sim::netloop::{simulate, LoopConfig, LoopState};
use sim::plant::PlantSpec;
use std::hint::black_box;
use std::time::Instant;

/// The default real-time session's loop: thesis-x, T = 1 ms, k = 10, Ke = 1,
/// be = 17, d = 1, steps of ±1 N.
fn loop_config(plant: &str) -> Result<LoopConfig> {
    let p = PlantSpec::parse(plant).map_err(|e| anyhow::anyhow!("{e}"))?;
    let c = LoopConfig::symmetric(p, 0.001, 1, 1.0, 17.0, 10.0, 0.0, 1.0);
    c.validate()?;
    Ok(c)
}

fn rate(ticks: u64, secs: f64) -> f64 {
    ticks as f64 / secs
}

fn time_step(cfg: &LoopConfig, ticks: u64) -> Result<f64> {
    let mut s = LoopState::new(cfg)?;
    let mut o = TickOutput::default();
    let t0 = Instant::now();
    for _ in 0..ticks {
        s.step_into(&mut o);
        black_box(&o);
    }
    Ok(rate(ticks, t0.elapsed().as_secs_f64()))
}

fn time_inlined(cfg: &LoopConfig, ticks: u64) -> Result<f64> {
    let mut s = InlinedLoop::new(cfg).context("no inlined baseline for this plant")?;
    let t0 = Instant::now();
    for _ in 0..ticks {
        black_box(s.step());
    }
    Ok(rate(ticks, t0.elapsed().as_secs_f64()))
}

/// Does the inlined loop compute what `LoopState::step` computes, bit for bit?
fn inlined_agrees(cfg: &LoopConfig, ticks: u64) -> Result<bool> {
    let mut a = LoopState::new(cfg)?;
    let mut b = InlinedLoop::new(cfg).context("no inlined baseline for this plant")?;
    for _ in 0..ticks {
        let o = a.step();
        let (x, c) = b.step();
        if o.user1.x[0].to_bits() != x.to_bits() || o.user1.c[0].to_bits() != c.to_bits() {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Best of `repeats` rates.
fn best(repeats: usize, mut f: impl FnMut() -> Result<f64>) -> Result<f64> {
    let mut b = 0.0f64;
    for _ in 0..repeats.max(1) {
        b = b.max(f()?);
    }
    Ok(b)
}

/// Runs the group.
pub fn run(ctx: &Ctx) -> Result<Vec<Figure>> {
    let lin = loop_config("thesis-x")?;
    let nl = loop_config("nonlinear")?;
    let ticks: u64 = if ctx.quick { 2_000_000 } else { 20_000_000 };
    let repeats = if ctx.quick { 3 } else { 5 };
    let agrees = inlined_agrees(&lin, 100_000)?;
    let base = best(repeats, || time_inlined(&lin, ticks))?;
    let step = best(repeats, || time_step(&lin, ticks))?;
    // simulate() keeps every row (~0.5 kB per tick): cap the run at ~260 MB.
    let sim_ticks = (ticks / 4).min(500_000);
    let simulate_rate = best(repeats, || {
        let t0 = Instant::now();
        let tr = simulate(&lin, sim_ticks)?;
        let r = rate(sim_ticks, t0.elapsed().as_secs_f64());
        black_box(tr);
        Ok(r)
    })?;
    let nl_ticks = if ctx.quick { 20_000 } else { 200_000 };
    let nl_rate = best(repeats, || time_step(&nl, nl_ticks))?;
    Ok(vec![
        Figure::new(
            "offline_step_ticks_per_s",
            step,
            Some(base),
            "ticks/s",
            Better::Higher,
            "hand-inlined loop of the same arithmetic (x axis, d = 1)",
        )
        .target(">= 2e7 ticks/s on one core", Some(step >= 2e7))
        .note(format!(
            "LoopState::step_into (rows written in place, black_box per tick), thesis-x, T = 1 ms, {ticks} ticks, best of {repeats}; \
             inlined baseline bit-identical to step over 1e5 ticks: {agrees}"
        )),
        Figure::new(
            "offline_simulate_ticks_per_s",
            simulate_rate,
            Some(base),
            "ticks/s",
            Better::Higher,
            "hand-inlined loop of the same arithmetic",
        )
        .note("sim::netloop::simulate: step plus pushing the three rows into Vecs"),
        Figure::new(
            "nonlinear_step_ticks_per_s",
            nl_rate,
            Some(step),
            "ticks/s",
            Better::Higher,
            "linear (thesis-x) LoopState::step, same run",
        )
        .note(format!(
            "3-DOF PHANToM, RK4 x{} substeps per tick per user; {:.0}x the 1 kHz real-time rate",
            sim::plant::build::NONLINEAR_SUBSTEPS,
            nl_rate / 1000.0
        )),
    ])
}
