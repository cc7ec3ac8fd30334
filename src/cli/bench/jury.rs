//! The Jury map on the thesis grid (1401 × 251, k = 1, d = 1, thesis-x, T = 0.01),
//! single- and multi-threaded, against the same algorithm in numpy (vectorised
//! over the grid) and `numpy.roots` per point, both run by python3 on the affine
//! coefficients A, B, C computed here, so both sides test the same polynomials.
//! The maps at d = 10, 50, 100 are in [`super::jury_delay`].

use super::{best_of, Better, Ctx, Figure};
use anyhow::{Context, Result};
use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};
use sim::region::{jury_map, jury_map_serial, thesis_grid, AffineCharPoly, JuryMap};
use sim::stability::Verdict;

/// The numpy baseline script, compiled in so the bench always runs the copy that
/// matches this binary (source: `bench/python/jury_numpy.py`).
const SCRIPT: &str = include_str!("../../../bench/python/jury_numpy.py");

/// What the Python side measured.
pub(super) struct PyResult {
    pub(super) vector_s: f64,
    pub(super) counts: [u64; 3],
    pub(super) roots_s_per_point: f64,
    roots_agree: u64,
    roots_compared: u64,
    numpy: String,
}

fn counts(m: &JuryMap) -> [u64; 3] {
    let mut c = [0u64; 3];
    for v in &m.verdicts {
        c[match v {
            Verdict::Stable => 0,
            Verdict::Marginal => 1,
            Verdict::Unstable => 2,
        }] += 1;
    }
    c
}

fn run_python(ctx: &Ctx, form: &AffineCharPoly, ke: &[f64], be: &[f64]) -> Result<PyResult> {
    run_python_on(ctx, form, ke, be, if ctx.quick { 1000 } else { 5000 })
}

/// The numpy baselines on `form` over `ke × be`, `numpy.roots` on `roots_points`.
pub(super) fn run_python_on(
    ctx: &Ctx,
    form: &AffineCharPoly,
    ke: &[f64],
    be: &[f64],
    roots_points: usize,
) -> Result<PyResult> {
    let req = serde_json::json!({
        "a": form.a, "b": form.b_ke, "c": form.c_be, "ke": ke, "be": be,
        "tol": sim::stability::JURY_REL_TOL,
        "repeats": if ctx.quick { 2 } else { 5 },
        "roots_points": roots_points,
    });
    let v = super::run_python(ctx, "jury_numpy.py", SCRIPT, &req)?;
    let f = |k: &str| v.get(k).and_then(|x| x.as_f64()).context(k.to_string());
    let c = |k: &str| {
        v.get("counts")
            .and_then(|c| c.get(k))
            .and_then(|x| x.as_u64())
            .context(k.to_string())
    };
    Ok(PyResult {
        vector_s: f("vector_s")?,
        counts: [c("stable")?, c("marginal")?, c("unstable")?],
        roots_s_per_point: f("roots_s_per_point")?,
        roots_agree: f("roots_agree")? as u64,
        roots_compared: f("roots_compared")? as u64,
        numpy: v
            .get("numpy")
            .and_then(|x| x.as_str())
            .unwrap_or("?")
            .to_string(),
    })
}

/// The thesis loop of the region figures at `k` (k = 1 here).
pub fn thesis_template(k: f64) -> Result<LoopConfig> {
    let plant = PlantSpec::parse("thesis-x").map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(LoopConfig::symmetric(
        plant, 0.01, 1, 1.0, 17.0, k, 0.0, 1.0,
    ))
}

/// Runs the group.
pub fn run(ctx: &Ctx) -> Result<Vec<Figure>> {
    let t = thesis_template(1.0)?;
    let grid = thesis_grid();
    let points = grid.len() as f64;
    let form = AffineCharPoly::new(&t, Axis::X)?;
    let repeats = if ctx.quick { 5 } else { 10 };
    let (serial_s, serial) = best_of(repeats, || jury_map_serial(&t, Axis::X, &grid, 1.0));
    let serial = serial?;
    // The pre-#14 path on the same points: the plain f64 table, no error bound.
    let (plain_s, plain_stable) = best_of(repeats, || {
        let mut buf = vec![0.0; form.len()];
        let mut stable = 0usize;
        for &be in &grid.be {
            for &ke in &grid.ke {
                form.eval_into(ke, be, &mut buf);
                stable += usize::from(sim::stability::jury_verdict(&buf) == Verdict::Stable);
            }
        }
        stable
    });
    let (par_s, par) = best_of(repeats, || jury_map(&t, Axis::X, &grid, 1.0, &|| {}));
    let par = par?;
    let ours = counts(&serial);
    let same_par = par == serial;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());

    let py = run_python(ctx, &form, &grid.ke, &grid.be);
    let (vec_ms, roots_ns, py_note) = match &py {
        Ok(p) => (
            Some(p.vector_s * 1e3),
            Some(p.roots_s_per_point * 1e9),
            format!(
                "numpy {}: verdicts (stable, marginal, unstable) ours {:?} numpy {:?} -> {}; \
                 numpy.roots agrees with the Jury verdict on {}/{} non-marginal sampled points",
                p.numpy,
                ours,
                p.counts,
                if p.counts == ours {
                    "agree"
                } else {
                    "DISAGREE"
                },
                p.roots_agree,
                p.roots_compared
            ),
        ),
        Err(e) => (
            None,
            None,
            format!("numpy baseline unavailable: {e:#}; our counts {ours:?}"),
        ),
    };
    let serial_ms = serial_s * 1e3;
    let par_ms = par_s * 1e3;
    let serial_ns_pt = serial_s * 1e9 / points;
    let met_ratio = |v: f64, base: Option<f64>, max_ratio: f64| base.map(|b| v / b <= max_ratio);
    Ok(vec![
        Figure::new(
            "jury_map_serial_ms",
            serial_ms,
            vec_ms,
            "ms",
            Better::Lower,
            "numpy vectorised Jury, whole grid",
        )
        .target(
            "<= 50 ms and ratio <= 0.1 (>= 10x numpy)",
            // Unknown (not "no") when the numpy baseline is unavailable.
            met_ratio(serial_ms, vec_ms, 0.1).map(|r| r && serial_ms <= 50.0),
        )
        .note(py_note),
        Figure::new(
            "jury_map_vs_plain_f64_ms",
            serial_ms,
            Some(plain_s * 1e3),
            "ms",
            Better::Lower,
            "the plain f64 table (pre-#14 map path), same points",
        )
        .note(format!(
            "stable points: certified rule {}, plain table {plain_stable}",
            ours[0]
        )),
        Figure::new(
            "jury_map_parallel_ms",
            par_ms,
            vec_ms,
            "ms",
            Better::Lower,
            "numpy vectorised Jury, whole grid",
        )
        .note(format!(
            "rayon, {threads} threads; serial/parallel = {:.2}; identical to serial: {same_par}",
            serial_ms / par_ms
        )),
        Figure::new(
            "jury_serial_ns_per_point",
            serial_ns_pt,
            roots_ns,
            "ns",
            Better::Lower,
            "numpy.roots per point (subsample)",
        )
        .target(
            "ratio <= 0.001 (>= 1000x numpy.roots)",
            met_ratio(serial_ns_pt, roots_ns, 0.001),
        ),
    ]
    .into_iter()
    .chain(super::jury_delay::run(ctx)?)
    .collect())
}
