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

/// The plain-Python baseline (`bench/python/loop_python.py`) of the inlined loop's
/// arithmetic: its rate in ticks/s and whether its final X₁, C₁ equal Rust's bit for
/// bit after the same number of ticks.
fn python_rate(ctx: &Ctx, cfg: &LoopConfig, ticks: u64) -> Result<(f64, bool)> {
    const SCRIPT: &str = include_str!("../../../bench/python/loop_python.py");
    let b = InlinedLoop::new(cfg).context("no inlined baseline for this plant")?;
    let (phi, gamma, c, [ke, be, k, bb, t, ks]) = b.constants();
    let mut rust = InlinedLoop::new(cfg).context("inlined loop")?;
    let mut last = (0.0, 0.0);
    for _ in 0..ticks {
        last = rust.step();
    }
    let req = serde_json::json!({
        "phi": phi, "gamma": gamma, "c": c, "ke": ke, "be": be, "k": k, "b": bb, "t": t,
        "ks": ks, "ticks": ticks, "repeats": if ctx.quick { 1 } else { 3 },
    });
    let v = super::run_python(ctx, "loop_python.py", SCRIPT, &req)?;
    let secs = v["seconds"].as_f64().context("seconds")?;
    let hex = |x: f64| -> String {
        // Python's float.hex(): 0x1.<13 hex digits>p<exp> for normal numbers.
        if x == 0.0 {
            return if x.is_sign_negative() {
                "-0x0.0p+0".into()
            } else {
                "0x0.0p+0".into()
            };
        }
        let bits = x.to_bits();
        let sign = if bits >> 63 == 1 { "-" } else { "" };
        let exp = ((bits >> 52) & 0x7ff) as i64 - 1023;
        let man = bits & ((1u64 << 52) - 1);
        format!("{sign}0x1.{man:013x}p{exp:+}")
    };
    let same = v["x1"].as_str() == Some(hex(last.0).as_str())
        && v["c1"].as_str() == Some(hex(last.1).as_str());
    Ok((ticks as f64 / secs, same))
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
    let py_ticks = if ctx.quick { 50_000 } else { 200_000 };
    let python = python_rate(ctx, &lin, py_ticks);
    let nl_ticks = if ctx.quick { 20_000 } else { 200_000 };
    let nl_rate = best(repeats, || time_step(&nl, nl_ticks))?;
    let (py_rate, py_same, py_note) = match python {
        Ok((r, same)) => (Some(r), same, String::new()),
        Err(e) => (None, false, format!("; Python baseline unavailable: {e}")),
    };
    Ok(vec![
        Figure::new(
            "offline_step_vs_python_ticks_per_s",
            step,
            py_rate,
            "ticks/s",
            Better::Higher,
            "plain Python of the same per-tick arithmetic (bench/python/loop_python.py)",
        )
        .note(format!(
            "Python ran {py_ticks} ticks; its final X1 and C1 equal Rust's bit for bit: {py_same}{py_note}"
        )),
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
