//! The stability map at the delays real networks have: d = 10, 50 and 100 ticks on a
//! subsample of the thesis grid (k = 1, thesis-x, T = 0.01), beside the same-run
//! numpy baselines (the vectorised f64 table and `numpy.roots` per point), the share
//! of points the checked f64 Jury decides, and the cost of the exact path (the
//! certified winding count) per point.

use super::jury::{run_python_on, thesis_template};
use super::{best_of, Better, Ctx, Figure};
use anyhow::Result;
use sim::lti::max_modulus;
use sim::plant::Axis;
use sim::region::{jury_map_serial, thesis_grid, AffineCharPoly, Grid};
use sim::stability::decide::decide_winding;
use sim::stability::jury_checked::jury_verdict_checked;
use sim::stability::{Verdict, MARGINAL_TOL};

/// The delays measured, ticks.
pub const DELAYS: [usize; 3] = [10, 50, 100];

/// Every `sk`-th Ke and `sb`-th be of the thesis grid.
fn subgrid(sk: usize, sb: usize) -> Grid {
    let g = thesis_grid();
    Grid {
        ke: g.ke.iter().step_by(sk).copied().collect(),
        be: g.be.iter().step_by(sb).copied().collect(),
    }
}

/// Runs the group's delay figures.
pub fn run(ctx: &Ctx) -> Result<Vec<Figure>> {
    let grid = if ctx.quick {
        subgrid(28, 10)
    } else {
        subgrid(10, 5)
    };
    let mut out = Vec::new();
    for d in DELAYS {
        let mut t = thesis_template(1.0)?;
        t.delays = [d, d];
        let form = AffineCharPoly::new(&t, Axis::X)?;
        let (map_s, map) = best_of(if ctx.quick { 1 } else { 2 }, || {
            jury_map_serial(&t, Axis::X, &grid, 1.0)
        });
        let map = map?;
        // How the rule split the points, and the exact path's cost per point.
        let mut buf = vec![0.0; form.len()];
        let mut by_jury = 0usize;
        let mut exact_s = 0.0;
        let mut exact_n = 0usize;
        let mut root_cmp = (0usize, 0usize);
        for (j, &be) in grid.be.iter().enumerate() {
            for (i, &ke) in grid.ke.iter().enumerate() {
                form.eval_into(ke, be, &mut buf);
                by_jury += usize::from(jury_verdict_checked(&buf, MARGINAL_TOL).is_some());
                // Exact path and roots on an evenly strided subsample.
                if (i + j * grid.ke.len()) % 7 == 0 {
                    let t0 = std::time::Instant::now();
                    let w = std::hint::black_box(decide_winding(&buf, MARGINAL_TOL)).verdict;
                    exact_s += t0.elapsed().as_secs_f64();
                    exact_n += 1;
                    let rho = max_modulus(&sim::lti::Poly::new(buf.clone()).roots());
                    if (rho - 1.0).abs() > 1e-6 {
                        root_cmp.1 += 1;
                        let rv = if rho < 1.0 {
                            Verdict::Stable
                        } else {
                            Verdict::Unstable
                        };
                        root_cmp.0 += usize::from(map.at(i, j) == rv && w == rv);
                    }
                }
            }
        }
        let py = run_python_on(
            ctx,
            &form,
            &grid.ke,
            &grid.be,
            if ctx.quick { 200 } else { 1000 },
        );
        let n = grid.len() as f64;
        let stable = map.stable_count();
        let (vec_ms, roots_ns, py_note) = match &py {
            Ok(p) => (
                Some(p.vector_s * 1e3),
                Some(p.roots_s_per_point * 1e9),
                format!(
                    "numpy's f64 table says stable at {} points, ours (certified) at {stable}",
                    p.counts[0]
                ),
            ),
            Err(e) => (None, None, format!("numpy baseline unavailable: {e:#}")),
        };
        out.push(
            Figure::new(
                &format!("map_d{d}_ms"),
                map_s * 1e3,
                vec_ms,
                "ms",
                Better::Lower,
                "numpy vectorised f64 Jury, same points",
            )
            .note(format!(
                "d = {d}: {} x {} points of the thesis grid; checked f64 Jury decided {by_jury} ({:.1} %), the winding count the rest; {py_note}; \
                 verdict and winding both equal the roots' on {}/{} sampled points with |rho - 1| > 1e-6",
                grid.ke.len(),
                grid.be.len(),
                100.0 * by_jury as f64 / n,
                root_cmp.0,
                root_cmp.1
            )),
        );
        out.push(Figure::new(
            &format!("exact_d{d}_us_per_point"),
            exact_s * 1e6 / exact_n.max(1) as f64,
            roots_ns.map(|x| x / 1e3),
            "us",
            Better::Lower,
            "numpy.roots per point",
        ));
    }
    Ok(out)
}
