//! Tables 3-1..3-3 and the `(Ke, be)` bounds of §3.6, ours beside the thesis's.
//!
//! **Tables.** "Minimum/Maximum Re(g11) and Re(g22) over frequency [0, 2π]" for the
//! printed device TFs (2-98), (2-100), (2-102), backward rectangular, T = 0.01 s, on
//! the thesis grid `k·0.1π`. Since `g11 = HD1` and `g22 = HD2` (3-14), these are
//! extremes of `Re HD(e^{jω})` and do not depend on the coupling. (Table 3-3 heads
//! its columns "HD1(s)", "HD2(s)": the same quantities.) The thesis prints four
//! decimals, so a reproduced entry must lie within half a unit of the fourth decimal,
//! [`PRINTED_HALF_UNIT`] = 5e-5; every entry does. The fine-grid extremes are given
//! beside: the maximum on the coarse grid is sampled at `0.1π`, below the true peak.
//!
//! **Bounds.** "Ke ≤ 1400 and be ≤ 25" (x), "2400, 38" (y), "4300, 56" (z) are read
//! as the extent of the region in `Ke, be ≥ 0`, rounded up to set the figure axes.
//! We report the exact extent on the thesis grid and on the fine grid.

use super::grid::FrequencyGrid;
use super::immittance::{TwoPort, TwoPortOptions};
use super::low_frequency::low_frequency_slab;
use super::region::{thesis_bounds, Slabs};
use super::PassivityError;
use crate::plant::{Axis, PlantSpec};
use serde::{Deserialize, Serialize};

/// Half a unit in the last printed place of Tables 3-1..3-3 ((m/s)/N).
pub const PRINTED_HALF_UNIT: f64 = 0.5e-4;

/// One entry of Tables 3-1..3-3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableRow {
    /// `3-1`, `3-2` or `3-3`.
    pub table: String,
    /// Device axis.
    pub axis: Axis,
    /// `min Re(g11)`, `max Re(g11)`, `min Re(g22)` or `max Re(g22)`.
    pub quantity: String,
    /// The printed value, (m/s)/N.
    pub thesis: f64,
    /// Ours on the thesis grid, (m/s)/N.
    pub ours: f64,
    /// `|ours − thesis|`.
    pub abs_error: f64,
    /// `|ours − thesis|/|thesis|`; `None` when the thesis value is 0.
    pub rel_error: Option<f64>,
    /// True when `abs_error ≤ PRINTED_HALF_UNIT`.
    pub within_printed_rounding: bool,
    /// ω (rad/sample) where ours is attained on the thesis grid.
    pub omega_rad_per_sample: f64,
    /// The same extreme on the fine grid ((0, π]; ω = 0 itself is excluded), (m/s)/N.
    pub ours_fine: f64,
    /// ω (rad/sample) where the fine-grid extreme is attained.
    pub omega_fine_rad_per_sample: f64,
    /// What the row means and how it compares.
    pub note: String,
}

/// `(table, [min, max])` as printed, per axis.
fn printed(axis: Axis) -> (&'static str, f64, f64) {
    match axis {
        Axis::X => ("3-1", 0.0, 0.0722),
        Axis::Y => ("3-2", 0.0, 0.0454),
        Axis::Z => ("3-3", 0.0, 0.0286),
    }
}

/// `(argmin, min, argmax, max)` of `f` over the grid.
fn extremes(
    grid: &FrequencyGrid,
    f: impl Fn(f64) -> Result<f64, PassivityError>,
) -> Result<(f64, f64, f64, f64), PassivityError> {
    let mut out = (0.0, f64::INFINITY, 0.0, f64::NEG_INFINITY);
    for &w in &grid.omega_rad_per_sample {
        let v = f(w)?;
        if v < out.1 {
            out.0 = w;
            out.1 = v;
        }
        if v > out.3 {
            out.2 = w;
            out.3 = v;
        }
    }
    Ok(out)
}

/// Rows of Tables 3-1..3-3 for the printed plants under `options` (the thesis:
/// [`TwoPortOptions::THESIS`]).
pub fn thesis_tables(options: &TwoPortOptions) -> Result<Vec<TableRow>, PassivityError> {
    let coarse = FrequencyGrid::thesis_coarse();
    let fine = FrequencyGrid::fine();
    let mut rows = Vec::new();
    for axis in Axis::ALL {
        let tp = TwoPort::from_plant(&PlantSpec::Thesis(axis), axis, *options)?;
        let (table, tmin, tmax) = printed(axis);
        for (entry, hd) in [("g11", tp.hd1()), ("g22", tp.hd2())] {
            let re = |w: f64| hd.value(w).map(|v| v.re);
            let c = extremes(&coarse, re)?;
            let f = extremes(&fine, re)?;
            for (kind, thesis, ours, w, ours_fine, wf) in [
                ("min", tmin, c.1, c.0, f.1, f.0),
                ("max", tmax, c.3, c.2, f.3, f.2),
            ] {
                let abs_error = (ours - thesis).abs();
                let note = match kind {
                    "min" => format!(
                        "Re HD = 0 at ω = 0 (zero of HD at s = 0); Re HD ≥ 0 elsewhere \
                         (backward rectangular keeps HD positive real). Fine grid \
                         (ω ≥ 1e-6): {ours_fine:.3e} at ω = {wf:.1e}, → 0 as ω → 0."
                    ),
                    _ => format!(
                        "coarse maximum at ω = 0.1π; the fine-grid peak is {ours_fine:.6} \
                         at ω = {wf:.4} rad/sample ({:+.2}% above the printed value)",
                        100.0 * (ours_fine - thesis) / thesis
                    ),
                };
                rows.push(TableRow {
                    table: table.into(),
                    axis,
                    quantity: format!("{kind} Re({entry})"),
                    thesis,
                    ours,
                    abs_error,
                    rel_error: (thesis != 0.0).then(|| abs_error / thesis.abs()),
                    within_printed_rounding: abs_error <= PRINTED_HALF_UNIT,
                    omega_rad_per_sample: w,
                    ours_fine,
                    omega_fine_rad_per_sample: wf,
                    note,
                });
            }
        }
    }
    Ok(rows)
}

/// One `(Ke, be)` bound of §3.6: the thesis's, ours on its grid, ours on the fine grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionRow {
    /// Device axis.
    pub axis: Axis,
    /// `Ke max` (N/m), `be max` (N·s/m) or `be max at Ke = 0` (N·s/m).
    pub quantity: String,
    /// The thesis's bound, if it states one.
    pub thesis: Option<f64>,
    /// Exact extent on the thesis grid.
    pub ours_coarse: Option<f64>,
    /// `(thesis − ours_coarse)/thesis`: how far the printed, rounded-up bound lies above.
    pub rel_error_coarse: Option<f64>,
    /// Exact extent on the fine grid.
    pub ours_fine: Option<f64>,
    /// The analytic `ω → 0⁺` value where one exists (`be max at Ke = 0` = μ).
    pub low_frequency_limit: Option<f64>,
    /// ω (rad/sample) of the binding frequency on the fine grid.
    pub binding_omega_fine_rad_per_sample: Option<f64>,
    /// What the row means and which value is right.
    pub note: String,
}

/// The bounds of §3.6 for the printed plants under `options`, coarse and fine.
pub fn thesis_region_rows(options: &TwoPortOptions) -> Result<Vec<RegionRow>, PassivityError> {
    let coarse = FrequencyGrid::thesis_coarse();
    let fine = FrequencyGrid::fine();
    let mut rows = Vec::new();
    for axis in Axis::ALL {
        let plant = PlantSpec::Thesis(axis).velocity_tf(axis);
        let tp = TwoPort::symmetric(&plant, *options)?;
        let bc = Slabs::new(&tp, &coarse)?.bounds();
        let bf = Slabs::new(&tp, &fine)?.bounds();
        let lim = low_frequency_slab(&plant, options).ok();
        let (tk, tb) = thesis_bounds(axis);
        let rel = |t: Option<f64>, o: Option<f64>| match (t, o) {
            (Some(t), Some(o)) => Some((t - o) / t),
            _ => None,
        };
        let fine_note = "the criterion must hold for all ω; the thesis grid skips \
                         (0, 0.314) rad/sample, where the device's slow pole (≈ 0.01 \
                         rad/sample) and the ω → 0⁺ limit bind. The fine grid is right \
                         (converged under 10× refinement)";
        for (quantity, thesis, oc, of, lf, bw) in [
            (
                "Ke max (N/m)",
                Some(tk),
                bc.ke_max_n_per_m,
                bf.ke_max_n_per_m,
                None,
                bf.ke_max_binding_omega_rad_per_sample,
            ),
            (
                "be max (N·s/m)",
                Some(tb),
                bc.be_max_n_s_per_m,
                bf.be_max_n_s_per_m,
                None,
                None,
            ),
            (
                "be max at Ke = 0 (N·s/m)",
                None,
                bc.be_max_at_ke0_n_s_per_m,
                bf.be_max_at_ke0_n_s_per_m,
                lim.map(|l| l.mu_n_s_per_m),
                bf.be_max_at_ke0_binding_omega_rad_per_sample,
            ),
        ] {
            let note = match thesis {
                Some(_) => {
                    format!("thesis bound read as the coarse-grid extent rounded up; {fine_note}")
                }
                None => format!(
                    "not printed; fine-grid value equals the analytic ω → 0⁺ limit \
                     b + kT/2; {fine_note}"
                ),
            };
            rows.push(RegionRow {
                axis,
                quantity: quantity.into(),
                thesis,
                ours_coarse: oc,
                rel_error_coarse: rel(thesis, oc),
                ours_fine: of,
                low_frequency_limit: lf,
                binding_omega_fine_rad_per_sample: bw,
                note,
            });
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Golden test against Tables 3-1..3-3: every entry within half a unit of the
    /// printed fourth decimal (the rounding of the printed values).
    #[test]
    fn tables_3_1_to_3_3_reproduce_to_the_printed_digits() {
        let rows = thesis_tables(&TwoPortOptions::THESIS).unwrap();
        assert_eq!(rows.len(), 12);
        for r in &rows {
            assert!(r.within_printed_rounding, "{r:?}");
            assert!(r.abs_error <= PRINTED_HALF_UNIT, "{r:?}");
            if r.quantity.starts_with("min") {
                assert_eq!(r.ours, 0.0, "{r:?}");
                assert!(r.ours_fine > 0.0 && r.ours_fine < 1e-8, "{r:?}");
            } else {
                assert!((r.omega_rad_per_sample - 0.1 * std::f64::consts::PI).abs() < 1e-12);
                assert!(r.ours_fine > r.ours && r.ours_fine < r.ours * 1.02, "{r:?}");
            }
        }
    }

    /// Which grid is right: a coupling inside the thesis-grid region violates (3-13)
    /// at a frequency the thesis grid skips, checked by an independent computation
    /// (backward-rectangular TF from the LTI toolkit, plain complex arithmetic).
    #[test]
    fn coarse_region_contains_couplings_that_violate_3_13() {
        use crate::lti::c2d_backward;
        use crate::netloop::Coupling;
        use nalgebra::Complex;
        let plant = PlantSpec::Thesis(Axis::X).velocity_tf(Axis::X);
        let tp = TwoPort::symmetric(&plant, TwoPortOptions::THESIS).unwrap();
        let coarse = Slabs::new(&tp, &FrequencyGrid::thesis_coarse()).unwrap();
        let fine = Slabs::new(&tp, &FrequencyGrid::fine()).unwrap();
        let hd = c2d_backward(&plant, 0.01);
        for (ke, be) in [(1000.0, 15.0), (1.0, 17.0), (100.0, 5.0), (0.0, 15.0)] {
            assert!(coarse.utilization(ke, be).unwrap() <= 1.0, "({ke}, {be})");
            assert!(fine.utilization(ke, be).unwrap() > 1.0, "({ke}, {be})");
            let w = fine.binding(ke, be).unwrap().omega_rad_per_sample;
            assert!(w < 0.1 * std::f64::consts::PI);
            let z = Complex::new(w.cos(), w.sin());
            let h = hd.eval(z);
            let vc = be + z * (ke * 0.01) / (z - 1.0);
            let g = -(h * h * vc * (z + 1.0) / (z * 2.0)) / z;
            let p = g * g;
            let lhs = 2.0 * h.re * h.re - p.re - p.norm();
            assert!(lhs < 0.0, "({ke}, {be}) at ω = {w}: {lhs}");
            let c = Coupling { ke, be };
            let v = crate::passivity::evaluate(&tp.matrix(w, c, c).unwrap());
            // The plain product loses digits at ω = 1e-6 (z − 1 from cos ω):
            // agreement to 1e-3 relative there, far better elsewhere.
            assert!(
                (v.llewellyn_3_13 - lhs).abs() < 1e-3 * lhs.abs(),
                "{v:?} vs {lhs}"
            );
        }
    }

    /// The printed bounds enclose the coarse-grid region and are within 5% of it
    /// (they were rounded up to set the figure axes); the fine-grid region is
    /// two orders of magnitude smaller.
    #[test]
    fn printed_bounds_are_the_rounded_up_coarse_extent() {
        let rows = thesis_region_rows(&TwoPortOptions::THESIS).unwrap();
        assert_eq!(rows.len(), 9);
        for r in &rows {
            let (c, f) = (r.ours_coarse.unwrap(), r.ours_fine.unwrap());
            if let Some(e) = r.rel_error_coarse {
                assert!((0.0..0.05).contains(&e), "{r:?}");
            }
            assert!(f < c, "{r:?}");
            if r.quantity.starts_with("Ke") {
                assert!(f < 0.02 * c, "{r:?}");
            }
            if let Some(l) = r.low_frequency_limit {
                assert!(((f - l) / l).abs() < 1e-6, "{r:?}");
            }
        }
    }
}
