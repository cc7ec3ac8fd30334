//! Criterion: the offline two-user loop in ticks/s (thesis-x, T = 1 ms, k = 10,
//! Ke = 1, be = 17, d = 1). Baseline in the same group: the hand-inlined floor
//! `sim::netloop::floor::InlinedLoop` (same arithmetic, x axis, no rows).
//!
//! Then, in the same session, plain Python of the same per-tick arithmetic
//! (`bench/python/loop_python.py`, the script `hapticnet bench` runs and checks bit for
//! bit) and the ratio against criterion's mean of `step_into`.
//! Run: `cargo bench --manifest-path bench/criterion/Cargo.toml --bench offline`.

mod common;

use criterion::{Criterion, Throughput};
use sim::netloop::floor::InlinedLoop;
use sim::netloop::offline::TickOutput;
use sim::netloop::{LoopConfig, LoopState};
use sim::plant::PlantSpec;
use std::hint::black_box;

const TICKS: u64 = 100_000;

fn cfg(plant: &str) -> LoopConfig {
    let p = PlantSpec::parse(plant).expect("known plant");
    LoopConfig::symmetric(p, 0.001, 1, 1.0, 17.0, 10.0, 0.0, 1.0)
}

fn bench(c: &mut Criterion) {
    let lin = cfg("thesis-x");
    let mut g = c.benchmark_group("offline_loop");
    g.throughput(Throughput::Elements(TICKS));
    g.bench_function("step_into", |b| {
        b.iter(|| {
            let mut s = LoopState::new(&lin).expect("config");
            let mut o = TickOutput::default();
            for _ in 0..TICKS {
                s.step_into(&mut o);
                black_box(&o);
            }
        })
    });
    g.bench_function("baseline_inlined_floor", |b| {
        b.iter(|| {
            let mut s = InlinedLoop::new(&lin).expect("floor");
            for _ in 0..TICKS {
                black_box(s.step());
            }
        })
    });
    let nl = cfg("nonlinear");
    g.throughput(Throughput::Elements(TICKS / 100));
    g.sample_size(10);
    g.bench_function("nonlinear_step_into", |b| {
        b.iter(|| {
            let mut s = LoopState::new(&nl).expect("config");
            let mut o = TickOutput::default();
            for _ in 0..TICKS / 100 {
                s.step_into(&mut o);
                black_box(&o);
            }
        })
    });
    g.finish();
}

/// Plain Python of the inlined loop's arithmetic, and the ratios to criterion's means.
fn python_ratio() {
    const PY_TICKS: u64 = 100_000;
    let lin = cfg("thesis-x");
    let floor = InlinedLoop::new(&lin).expect("floor");
    let (phi, gamma, c, [ke, be, k, bb, t, ks]) = floor.constants();
    let req = serde_json::json!({
        "phi": phi, "gamma": gamma, "c": c, "ke": ke, "be": be, "k": k, "b": bb, "t": t,
        "ks": ks, "ticks": PY_TICKS, "repeats": 3,
    });
    let per_tick = |id: &str| common::mean_s("offline_loop", id).map(|s| s / TICKS as f64);
    let Some(step) = per_tick("step_into") else {
        println!("ratio  offline loop: `step_into` not measured in this session; no ratio");
        return;
    };
    println!(
        "offline loop: {:.1} M ticks/s (criterion mean)",
        1e-6 / step
    );
    match common::python("loop_python.py", &req) {
        Ok(v) => match v["seconds"].as_f64() {
            Some(secs) => {
                let py = secs / PY_TICKS as f64;
                common::print_ratio("offline loop", step, py, "tick", "plain Python");
                if let Some(f) = per_tick("baseline_inlined_floor") {
                    common::print_ratio("inlined floor", f, py, "tick", "plain Python");
                }
            }
            None => println!("ratio  offline loop: no `seconds` in the Python answer"),
        },
        Err(e) => println!("ratio  offline loop: Python baseline unavailable ({e})"),
    }
}

fn main() {
    let mut c = common::criterion();
    bench(&mut c);
    c.final_summary();
    python_ratio();
}
