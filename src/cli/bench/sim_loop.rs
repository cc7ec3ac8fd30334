//! Offline two-user loop throughput (ticks/s on one core) against a hand-inlined
//! loop of the same arithmetic (x axis only, fixed-size arrays, no rows): the
//! floor of what the per-tick code can cost. The baseline's trajectory is checked
//! bit for bit against `LoopState::step` before it is timed.

use super::{Better, Ctx, Figure};
use anyhow::{Context, Result};
use sim::lti::{zoh_ss, Ss};
use sim::netloop::{simulate, LoopConfig, LoopState};
use sim::plant::{Axis, PlantSpec};
use std::hint::black_box;
use std::time::Instant;

/// Largest plant order of the inlined baseline.
const MAX_N: usize = 8;

/// The default real-time session's loop: thesis-x, T = 1 ms, k = 10, Ke = 1,
/// be = 17, d = 1, steps of ±1 N.
fn loop_config(plant: &str) -> Result<LoopConfig> {
    let p = PlantSpec::parse(plant).map_err(|e| anyhow::anyhow!("{e}"))?;
    let c = LoopConfig::symmetric(p, 0.001, 1, 1.0, 17.0, 10.0, 0.0, 1.0);
    c.validate()?;
    Ok(c)
}

/// The inlined loop: both plants as fixed arrays, d = 1, spring VE, step forces.
struct Inlined {
    n: usize,
    phi: [[f64; MAX_N]; MAX_N],
    gamma: [f64; MAX_N],
    c: [f64; MAX_N],
    x: [[f64; MAX_N]; 2],
    prev_x: [f64; 2],
    y_prev: [f64; 2],
    o_prev: [f64; 2],
    v_prev: f64,
    e_prev: f64,
    ke: f64,
    be: f64,
    k: f64,
    b: f64,
    t: f64,
    ks: f64,
    r: [f64; 2],
}

impl Inlined {
    fn new(cfg: &LoopConfig) -> Result<Inlined> {
        let tf = cfg.plants[0].velocity_tf_on(Axis::X);
        let ss = Ss::from_tf(&tf).context("plant not strictly proper")?;
        let z = zoh_ss(&ss, cfg.period_s);
        let n = ss.order();
        anyhow::ensure!(n <= MAX_N, "plant order {n} > {MAX_N}");
        let mut phi = [[0.0; MAX_N]; MAX_N];
        let mut gamma = [0.0; MAX_N];
        let mut c = [0.0; MAX_N];
        for i in 0..n {
            for (j, p) in phi[i].iter_mut().enumerate().take(n) {
                *p = z.phi[(i, j)];
            }
            gamma[i] = z.gamma[i];
            c[i] = z.c[i];
        }
        Ok(Inlined {
            n,
            phi,
            gamma,
            c,
            x: [[0.0; MAX_N]; 2],
            prev_x: [0.0; 2],
            y_prev: [0.0; 2],
            o_prev: [0.0; 2],
            v_prev: 0.0,
            e_prev: 0.0,
            ke: cfg.couplings[0].ke,
            be: cfg.couplings[0].be,
            k: cfg.ve.k,
            b: cfg.ve.b,
            t: cfg.period_s,
            ks: cfg.ks,
            r: [1.0, -1.0],
        })
    }

    /// One tick; returns (X₁, C₁).
    #[inline(always)]
    fn step(&mut self) -> (f64, f64) {
        let n = self.n;
        let mut xs = [0.0; 2];
        for (u, x) in xs.iter_mut().enumerate() {
            let mut y = 0.0;
            for i in 0..n {
                y += self.c[i] * self.x[u][i];
            }
            *x = y;
        }
        let xj = self.prev_x;
        self.prev_x = xs;
        let g = self.be + self.t * self.ke;
        let o1 = xs[0] - xj[1];
        let o2 = xs[1] - xj[0];
        let y1 = self.y_prev[0] + g * o1 - self.be * self.o_prev[0];
        let y2 = self.y_prev[1] + g * o2 - self.be * self.o_prev[1];
        self.y_prev = [y1, y2];
        self.o_prev = [o1, o2];
        let e = y1 - y2;
        let v = self.v_prev + self.t / 2.0 * (e + self.e_prev);
        let c1 = self.k * v + self.b * (v - self.v_prev) / self.t;
        let c2 = -c1;
        self.e_prev = e;
        self.v_prev = v;
        for (u, c) in [c1, c2].into_iter().enumerate() {
            let f = self.ks * (self.r[u] - c);
            let mut nx = [0.0; MAX_N];
            for (i, out) in nx.iter_mut().enumerate().take(n) {
                let mut acc = self.gamma[i] * f;
                for j in 0..n {
                    acc += self.phi[i][j] * self.x[u][j];
                }
                *out = acc;
            }
            self.x[u] = nx;
        }
        (xs[0], c1)
    }
}

fn rate(ticks: u64, secs: f64) -> f64 {
    ticks as f64 / secs
}

fn time_step(cfg: &LoopConfig, ticks: u64) -> Result<f64> {
    let mut s = LoopState::new(cfg)?;
    let t0 = Instant::now();
    for _ in 0..ticks {
        black_box(s.step());
    }
    Ok(rate(ticks, t0.elapsed().as_secs_f64()))
}

fn time_inlined(cfg: &LoopConfig, ticks: u64) -> Result<f64> {
    let mut s = Inlined::new(cfg)?;
    let t0 = Instant::now();
    for _ in 0..ticks {
        black_box(s.step());
    }
    Ok(rate(ticks, t0.elapsed().as_secs_f64()))
}

/// Does the inlined loop compute what `LoopState::step` computes, bit for bit?
fn inlined_agrees(cfg: &LoopConfig, ticks: u64) -> Result<bool> {
    let mut a = LoopState::new(cfg)?;
    let mut b = Inlined::new(cfg)?;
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
    let sim_ticks = ticks / 4;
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
            "LoopState::step, thesis-x, T = 1 ms, {ticks} ticks, best of {repeats}; \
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
