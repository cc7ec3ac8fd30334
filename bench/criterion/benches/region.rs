//! Criterion: the Jury map on the thesis grid (1401 × 251, k = 1, d = 1, thesis-x,
//! T = 0.01), serial and rayon-parallel. Baseline in the same group: the
//! table-keeping Jury test (`sim::stability::jury`, allocating) on a 1-in-50
//! subsample of the same polynomials, reported per point like the map.
//!
//! Then, in the same session, the numpy baseline of the same algorithm
//! (`bench/python/jury_numpy.py`: the vectorised Jury map, and `numpy.roots` per point)
//! on the same A, B, C, and the ratio against criterion's mean of `serial`.
//! Run: `cargo bench --manifest-path bench/criterion/Cargo.toml --bench region`.

mod common;

use criterion::{Criterion, Throughput};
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
    let mut g = c.benchmark_group(GROUP);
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

const GROUP: &str = "jury_map_thesis_grid";

/// The numpy baseline on the same polynomials, and the ratios to criterion's means.
fn numpy_ratio() {
    let t = template();
    let grid = thesis_grid();
    let form = AffineCharPoly::new(&t, Axis::X).expect("affine form");
    let req = serde_json::json!({
        "a": form.a, "b": form.b_ke, "c": form.c_be, "ke": grid.ke, "be": grid.be,
        "tol": sim::stability::JURY_REL_TOL, "repeats": 3, "roots_points": 2000,
    });
    let Some(serial) = common::mean_s(GROUP, "serial") else {
        println!("ratio  jury map: `serial` not measured in this session; no ratio");
        return;
    };
    match common::python("jury_numpy.py", &req) {
        Ok(v) => {
            let points = grid.len() as f64;
            let ours = jury_map_serial(&t, Axis::X, &grid, 1.0).expect("map");
            let stable = ours
                .verdicts
                .iter()
                .filter(|&&v| v == sim::stability::Verdict::Stable)
                .count() as u64;
            println!(
                "numpy {}: stable points numpy {} ours {stable}",
                v["numpy"].as_str().unwrap_or("?"),
                v["counts"]["stable"]
            );
            if let Some(vs) = v["vector_s"].as_f64() {
                common::print_ratio("Jury map, 1 thread", serial, vs, "map", "numpy vectorised");
            }
            if let Some(rs) = v["roots_s_per_point"].as_f64() {
                common::print_ratio("per point", serial / points, rs, "point", "numpy.roots");
            }
            if let Some(par) = common::mean_s(GROUP, "rayon") {
                let vs = v["vector_s"].as_f64().unwrap_or(f64::NAN);
                common::print_ratio("Jury map, rayon", par, vs, "map", "numpy vectorised");
            }
        }
        Err(e) => println!("ratio  jury map: numpy baseline unavailable ({e})"),
    }
}

fn main() {
    let mut c = common::criterion();
    bench(&mut c);
    c.final_summary();
    numpy_ratio();
}
