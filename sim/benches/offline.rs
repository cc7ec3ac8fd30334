//! Criterion: the offline two-user loop in ticks/s (thesis-x, T = 1 ms, k = 10,
//! Ke = 1, be = 17, d = 1). Baseline in the same group: the hand-inlined floor
//! `sim::netloop::floor::InlinedLoop` (same arithmetic, x axis, no rows).
//! Run: `cargo bench -p sim --bench offline`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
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

criterion_group!(benches, bench);
criterion_main!(benches);
