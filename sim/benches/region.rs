//! Criterion: the Jury map on the thesis grid (1401 × 251, k = 1, d = 1, thesis-x,
//! T = 0.01), serial and rayon-parallel. Baseline in the same group: the
//! table-keeping Jury test (`sim::stability::jury`, allocating) on a 1-in-50
//! subsample of the same polynomials, reported per point like the map.
//! Run: `cargo bench -p sim --bench region`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sim::lti::Poly;
use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};
use sim::region::{jury_map, jury_map_serial, thesis_grid, AffineCharPoly};
use std::hint::black_box;

fn template() -> LoopConfig {
    let p = PlantSpec::parse("thesis-x").expect("known plant");
    LoopConfig::symmetric(p, 0.01, 1, 1.0, 17.0, 1.0, 0.0, 1.0)
}

fn bench(c: &mut Criterion) {
    let t = template();
    let grid = thesis_grid();
    let mut g = c.benchmark_group("jury_map_thesis_grid");
    g.sample_size(10);
    g.throughput(Throughput::Elements(grid.len() as u64));
    g.bench_function("serial", |b| {
        b.iter(|| jury_map_serial(black_box(&t), Axis::X, &grid, 1.0).expect("map"))
    });
    g.bench_function("rayon", |b| {
        b.iter(|| jury_map(black_box(&t), Axis::X, &grid, 1.0, &|| {}).expect("map"))
    });
    // Baseline: the allocating Jury test on every 50th point, scaled by Throughput.
    let form = AffineCharPoly::new(&t, Axis::X).expect("affine form");
    let points: Vec<(f64, f64)> = grid
        .be
        .iter()
        .flat_map(|&be| grid.ke.iter().map(move |&ke| (ke, be)))
        .step_by(50)
        .collect();
    g.throughput(Throughput::Elements(points.len() as u64));
    g.bench_function("baseline_table_jury_subsample", |b| {
        let mut buf = vec![0.0; form.len()];
        b.iter(|| {
            let mut stable = 0usize;
            for &(ke, be) in &points {
                form.eval_into(ke, be, &mut buf);
                let v = sim::stability::jury(&Poly::new(buf.clone())).verdict;
                stable += usize::from(v == sim::stability::Verdict::Stable);
            }
            stable
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
