//! The `(Ke, be)` region where the criteria hold over a frequency grid.
//!
//! **Exact form.** With equal couplings `VC1 = VC2 = VC = be + Ke·c` (§3.6 item (2),
//! (3-42)), `g12 = g21 = A·VC` ([`super::immittance`]), and both (3-37) and (3-13)
//! reduce at each frequency to
//!
//! ```text
//! |Re(A·VC)| ≤ √(Re g11 · Re g22)   ⟺   |α·be + β·Ke| ≤ 1,
//! α = Re A / √(Re g11 Re g22),   β = Re(A·c) / √(Re g11 Re g22),
//! ```
//!
//! a slab between two parallel lines through the `(Ke, be)` plane, symmetric about
//! the origin. The region over a grid is the intersection of the slabs ([`Slabs`]):
//! a convex polygon. For a fixed `Ke` the admissible `be` is one interval
//! ([`Slabs::be_interval`]); the worst-case utilization `max_ω |α be + β Ke|` is the
//! upper envelope of `2N` lines in `be` whose slopes do not depend on `Ke`, so a
//! whole map costs `O(N_Ke·(N_ω + N_be))` after one sort ([`region_map`]).
//! [`region_map_brute`] evaluates the general criteria of [`super::criteria`] at
//! every grid point and frequency instead; the two are tested to agree.
//!
//! Frequencies where `Re g11 Re g22 = 0` and `A = A·c = 0` (`ω = 0` and `ω = π` for
//! the thesis's model) impose nothing. If `Re g11 Re g22 < 0` somewhere, (3-13) and
//! (3-37) fail for every coupling.
//!
//! **Bounding box.** The thesis reports the region as `Ke ≤ 1400`, `be ≤ 25` (x axis)
//! and draws Figures 3-6..3-8 on `[0, 1400] × [0, 25]` (steps 1 and 0.1). We read
//! these as the extent of the region in the quadrant `Ke ≥ 0`, `be ≥ 0`, rounded up,
//! and compute that extent exactly on a grid ([`RegionBounds`]).

use super::admittance::reduce_omega;
use super::criteria::evaluate;
use super::grid::FrequencyGrid;
use super::immittance::{ImmittanceSample, TwoPort};
use super::PassivityError;
use crate::netloop::Coupling;
use crate::plant::Axis;
use serde::{Deserialize, Serialize};

/// The `(Ke, be)` grid of a map: Ke in N/m, be in N·s/m, both strictly increasing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionAxes {
    /// Coupling spring values, N/m.
    pub ke_n_per_m: Vec<f64>,
    /// Coupling damper values, N·s/m.
    pub be_n_s_per_m: Vec<f64>,
}

fn check_axis(name: &str, v: &[f64]) -> Result<(), PassivityError> {
    if v.is_empty() {
        return Err(PassivityError::BadAxes(format!("{name} axis is empty")));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(PassivityError::BadAxes(format!(
            "{name} axis is not finite"
        )));
    }
    if v.windows(2).any(|p| p[0] >= p[1]) {
        return Err(PassivityError::BadAxes(format!(
            "{name} axis must be strictly increasing"
        )));
    }
    Ok(())
}

fn steps(max: f64, step: f64, name: &str) -> Result<Vec<f64>, PassivityError> {
    if !(max.is_finite() && step.is_finite() && max >= 0.0 && step > 0.0) {
        return Err(PassivityError::BadAxes(format!(
            "{name}: need finite max ≥ 0 and step > 0 (got {max}, {step})"
        )));
    }
    let n = (max / step + 1e-9).floor() as usize + 1;
    if n > 10_000_000 {
        return Err(PassivityError::BadAxes(format!(
            "{name}: {n} points is too many"
        )));
    }
    Ok((0..n).map(|i| i as f64 * step).collect())
}

impl RegionAxes {
    /// Axes from explicit values (non-empty, finite, strictly increasing).
    pub fn new(ke_n_per_m: Vec<f64>, be_n_s_per_m: Vec<f64>) -> Result<Self, PassivityError> {
        check_axis("Ke", &ke_n_per_m)?;
        check_axis("be", &be_n_s_per_m)?;
        Ok(RegionAxes {
            ke_n_per_m,
            be_n_s_per_m,
        })
    }

    /// `Ke = 0, step, … ≤ ke_max` (N/m) and `be = 0, step, … ≤ be_max` (N·s/m).
    pub fn linspace(
        ke_max_n_per_m: f64,
        ke_step_n_per_m: f64,
        be_max_n_s_per_m: f64,
        be_step_n_s_per_m: f64,
    ) -> Result<Self, PassivityError> {
        RegionAxes::new(
            steps(ke_max_n_per_m, ke_step_n_per_m, "Ke")?,
            steps(be_max_n_s_per_m, be_step_n_s_per_m, "be")?,
        )
    }

    /// The axes of Figures 3-6, 3-7, 3-8: `Ke ∈ [0, 1400 | 2400 | 4300]` step 1 and
    /// `be ∈ [0, 25 | 38 | 56]` step 0.1 for x, y, z.
    pub fn thesis_figure(axis: Axis) -> Self {
        let (k, b) = thesis_bounds(axis);
        RegionAxes::linspace(k, 1.0, b, 0.1).expect("constant axes are valid")
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.ke_n_per_m.len() * self.be_n_s_per_m.len()
    }

    /// True when there are no points (never, for axes built here).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Row-major index of `(Ke[i_ke], be[i_be])`.
    pub fn index(&self, i_ke: usize, i_be: usize) -> usize {
        i_ke * self.be_n_s_per_m.len() + i_be
    }
}

/// The thesis's bounds `(Ke_max N/m, be_max N·s/m)` for an axis (§3.6).
pub fn thesis_bounds(axis: Axis) -> (f64, f64) {
    match axis {
        Axis::X => (1400.0, 25.0),
        Axis::Y => (2400.0, 38.0),
        Axis::Z => (4300.0, 56.0),
    }
}

/// One frequency's constraint `|α·be + β·Ke| ≤ 1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Slab {
    /// ω in rad/sample.
    pub omega_rad_per_sample: f64,
    /// α in m/(N·s) (multiplies be).
    pub alpha: f64,
    /// β in m/N (multiplies Ke).
    pub beta: f64,
}

impl Slab {
    fn value(&self, ke: f64, be: f64) -> f64 {
        self.alpha * be + self.beta * ke
    }
}

/// Extent of the region in the quadrant `Ke ≥ 0, be ≥ 0` over one grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RegionBounds {
    /// Largest Ke (N/m) with some be ≥ 0 in the region; `None` if the region is
    /// empty or unbounded in Ke.
    pub ke_max_n_per_m: Option<f64>,
    /// The be (N·s/m) at that corner.
    pub be_at_ke_max_n_s_per_m: Option<f64>,
    /// Frequency (rad/sample, folded into [0, π]) of the slab that binds there.
    pub ke_max_binding_omega_rad_per_sample: Option<f64>,
    /// Largest be (N·s/m) in the region with Ke ≥ 0; `None` if empty or unbounded.
    pub be_max_n_s_per_m: Option<f64>,
    /// The Ke (N/m) at that corner.
    pub ke_at_be_max_n_per_m: Option<f64>,
    /// Largest be (N·s/m) at Ke = 0.
    pub be_max_at_ke0_n_s_per_m: Option<f64>,
    /// Frequency (rad/sample, folded into [0, π]) of the slab that binds at
    /// (0, be_max_at_ke0).
    pub be_max_at_ke0_binding_omega_rad_per_sample: Option<f64>,
}

/// The exact region over a grid: an intersection of slabs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Slabs {
    /// Name of the frequency grid.
    pub grid: String,
    /// Number of frequencies in the grid.
    pub omega_count: usize,
    /// (3-8) = (3-11) holds at every frequency of the grid.
    pub passes_3_8: bool,
    /// (3-9) = (3-12) holds at every frequency of the grid.
    pub passes_3_9: bool,
    /// Constraints `|α be + β Ke| ≤ 1`, one per frequency with `Re g11 Re g22 > 0`.
    pub slabs: Vec<Slab>,
    /// Frequencies with `Re g11 Re g22 = 0` but a non-zero cross term: there the
    /// criterion needs `α be + β Ke = 0` exactly (α = Re A, β = Re(A c)).
    pub lines: Vec<Slab>,
    /// Frequencies with `Re g11 Re g22 < 0`: (3-13) and (3-37) fail for any coupling.
    pub failing_omegas_rad_per_sample: Vec<f64>,
}

impl Slabs {
    /// Builds the slabs from samples of (3-14).
    pub fn from_samples(grid: &str, samples: &[ImmittanceSample]) -> Self {
        let mut out = Slabs {
            grid: grid.to_string(),
            omega_count: samples.len(),
            passes_3_8: true,
            passes_3_9: true,
            slabs: Vec::new(),
            lines: Vec::new(),
            failing_omegas_rad_per_sample: Vec::new(),
        };
        for s in samples {
            let (r1, r2) = (s.g11.re, s.g22.re);
            out.passes_3_8 &= r1 >= 0.0;
            out.passes_3_9 &= r2 >= 0.0;
            let y = r1 * r2;
            let (ra, rac) = (s.a.re, s.ac.re);
            let w = s.omega_rad_per_sample;
            if y > 0.0 {
                let q = y.sqrt();
                if ra != 0.0 || rac != 0.0 {
                    out.slabs.push(Slab {
                        omega_rad_per_sample: w,
                        alpha: ra / q,
                        beta: rac / q,
                    });
                }
            } else if y == 0.0 {
                if ra != 0.0 || rac != 0.0 {
                    out.lines.push(Slab {
                        omega_rad_per_sample: w,
                        alpha: ra,
                        beta: rac,
                    });
                }
            } else {
                out.failing_omegas_rad_per_sample.push(w);
            }
        }
        out
    }

    /// Builds the slabs of `two_port` over `grid`.
    pub fn new(two_port: &TwoPort, grid: &FrequencyGrid) -> Result<Self, PassivityError> {
        Ok(Slabs::from_samples(&grid.name, &two_port.samples(grid)?))
    }

    /// `max_ω` utilization of (3-13) (= (3-37)) at `(Ke N/m, be N·s/m)`; the criteria
    /// hold over the grid iff it is `≤ 1`. `None`: fails for every scale.
    pub fn utilization(&self, ke: f64, be: f64) -> Option<f64> {
        if !self.failing_omegas_rad_per_sample.is_empty()
            || self.lines.iter().any(|l| l.value(ke, be) != 0.0)
        {
            return None;
        }
        Some(
            self.slabs
                .iter()
                .map(|s| s.value(ke, be).abs())
                .fold(0.0, f64::max),
        )
    }

    /// The slab with the largest utilization at `(Ke, be)`: the binding frequency.
    pub fn binding(&self, ke: f64, be: f64) -> Option<Slab> {
        self.slabs
            .iter()
            .copied()
            .max_by(|a, b| a.value(ke, be).abs().total_cmp(&b.value(ke, be).abs()))
    }

    /// The interval of be (N·s/m) where the criteria hold at this Ke (N/m), `None` if
    /// empty. Ends may be infinite.
    pub fn be_interval(&self, ke: f64) -> Option<(f64, f64)> {
        if !self.failing_omegas_rad_per_sample.is_empty() {
            return None;
        }
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for s in &self.slabs {
            let k = s.beta * ke;
            if s.alpha == 0.0 {
                if k.abs() > 1.0 {
                    return None;
                }
                continue;
            }
            let (a, b) = ((-1.0 - k) / s.alpha, (1.0 - k) / s.alpha);
            let (l, u) = if s.alpha > 0.0 { (a, b) } else { (b, a) };
            lo = lo.max(l);
            hi = hi.min(u);
        }
        for l in &self.lines {
            let k = l.beta * ke;
            if l.alpha == 0.0 {
                if k != 0.0 {
                    return None;
                }
                continue;
            }
            let b = -k / l.alpha;
            lo = lo.max(b);
            hi = hi.min(b);
        }
        (lo <= hi).then_some((lo, hi))
    }

    fn quadrant_interval(&self, ke: f64) -> Option<(f64, f64)> {
        let (lo, hi) = self.be_interval(ke)?;
        (hi >= 0.0).then_some((lo.max(0.0), hi))
    }

    /// The region's extent in the quadrant `Ke ≥ 0, be ≥ 0` (bisection and golden
    /// section on the convex region, to about 1e-12 relative).
    pub fn bounds(&self) -> RegionBounds {
        let mut b = RegionBounds {
            ke_max_n_per_m: None,
            be_at_ke_max_n_s_per_m: None,
            ke_max_binding_omega_rad_per_sample: None,
            be_max_n_s_per_m: None,
            ke_at_be_max_n_per_m: None,
            be_max_at_ke0_n_s_per_m: None,
            be_max_at_ke0_binding_omega_rad_per_sample: None,
        };
        let Some((_, hi0)) = self.quadrant_interval(0.0) else {
            return b;
        };
        if hi0.is_finite() {
            b.be_max_at_ke0_n_s_per_m = Some(hi0);
            b.be_max_at_ke0_binding_omega_rad_per_sample = self
                .binding(0.0, hi0)
                .map(|s| folded(s.omega_rad_per_sample));
        }
        // Ke: the feasible Ke ≥ 0 form an interval [0, K*] (convex region).
        let mut hi = 1.0;
        while self.quadrant_interval(hi).is_some() {
            hi *= 2.0;
            if hi > 1e15 {
                return b;
            }
        }
        let mut lo = 0.0;
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if self.quadrant_interval(mid).is_some() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let k_star = lo;
        b.ke_max_n_per_m = Some(k_star);
        if let Some((l, u)) = self.quadrant_interval(k_star) {
            let be = if u.is_finite() { 0.5 * (l + u) } else { l };
            b.be_at_ke_max_n_s_per_m = Some(be);
            b.ke_max_binding_omega_rad_per_sample = self
                .binding(k_star, be)
                .map(|s| folded(s.omega_rad_per_sample));
        }
        // be: maximize the concave upper end of the interval over [0, K*].
        let f = |ke: f64| {
            self.quadrant_interval(ke)
                .map_or(f64::NEG_INFINITY, |(_, u)| u)
        };
        if !f(0.0).is_finite() {
            return b;
        }
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut a, mut c) = (0.0, k_star);
        let (mut x1, mut x2) = (c - g * (c - a), a + g * (c - a));
        let (mut f1, mut f2) = (f(x1), f(x2));
        for _ in 0..200 {
            if c - a <= 1e-13 * k_star.max(1e-300) {
                break;
            }
            if f1 < f2 {
                a = x1;
                x1 = x2;
                f1 = f2;
                x2 = a + g * (c - a);
                f2 = f(x2);
            } else {
                c = x2;
                x2 = x1;
                f2 = f1;
                x1 = c - g * (c - a);
                f1 = f(x1);
            }
        }
        let mut best = (0.0, f(0.0));
        for x in [x1, x2, k_star] {
            let v = f(x);
            if v > best.1 {
                best = (x, v);
            }
        }
        b.ke_at_be_max_n_per_m = Some(best.0);
        b.be_max_n_s_per_m = Some(best.1);
        b
    }

    /// The map over `axes` by the exact method (see module docs).
    pub fn map(&self, axes: &RegionAxes) -> Result<RegionMap, PassivityError> {
        check_axis("Ke", &axes.ke_n_per_m)?;
        check_axis("be", &axes.be_n_s_per_m)?;
        let n = axes.len();
        let mut margin: Vec<Option<f64>> = Vec::with_capacity(n);
        // Lines ±(α be + β Ke), sorted by slope once.
        let mut lines: Vec<(f64, f64)> = self
            .slabs
            .iter()
            .flat_map(|s| [(s.alpha, s.beta), (-s.alpha, -s.beta)])
            .collect();
        lines.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut hull: Vec<(f64, f64)> = Vec::with_capacity(lines.len());
        let always_fails = !self.failing_omegas_rad_per_sample.is_empty();
        for &ke in &axes.ke_n_per_m {
            upper_envelope(&lines, ke, &mut hull);
            let mut j = 0;
            for &be in &axes.be_n_s_per_m {
                let rho = if hull.is_empty() {
                    0.0
                } else {
                    while j + 1 < hull.len()
                        && hull[j + 1].0 * be + hull[j + 1].1 >= hull[j].0 * be + hull[j].1
                    {
                        j += 1;
                    }
                    hull[j].0 * be + hull[j].1
                };
                let ok = !always_fails && self.lines.iter().all(|l| l.value(ke, be) == 0.0);
                margin.push(ok.then_some(1.0 - rho.max(0.0)));
            }
        }
        let mask: Vec<bool> = margin.iter().map(|m| m.is_some_and(|m| m >= 0.0)).collect();
        Ok(RegionMap::assemble(
            self,
            axes,
            "exact",
            mask.clone(),
            mask,
            margin,
        ))
    }
}

/// `ω` folded into `[0, π]` (the criteria are even and 2π-periodic in ω).
fn folded(omega_rad_per_sample: f64) -> f64 {
    reduce_omega(omega_rad_per_sample).abs()
}

/// Upper envelope of the lines `y = s·x + q·ke` (sorted by slope `s`), as `(s, t)`.
fn upper_envelope(lines: &[(f64, f64)], ke: f64, hull: &mut Vec<(f64, f64)>) {
    hull.clear();
    for &(s, q) in lines {
        let t = q * ke;
        if let Some(&(ls, lt)) = hull.last() {
            if ls == s {
                if t <= lt {
                    continue;
                }
                hull.pop();
            }
        }
        while hull.len() >= 2 {
            let (s1, t1) = hull[hull.len() - 2];
            let (s2, t2) = hull[hull.len() - 1];
            if (t - t1) * (s2 - s1) >= (t2 - t1) * (s - s1) {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push((s, t));
    }
}

/// Pass/fail of each criterion at every `(Ke, be)` of a grid, for equal couplings
/// on both sides, over one frequency grid. Indexing is row-major:
/// `i = i_ke · be_n_s_per_m.len() + i_be` ([`RegionAxes::index`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionMap {
    /// Ke axis, N/m.
    pub ke_n_per_m: Vec<f64>,
    /// be axis, N·s/m.
    pub be_n_s_per_m: Vec<f64>,
    /// Name of the frequency grid.
    pub grid: String,
    /// Number of frequencies.
    pub omega_count: usize,
    /// `exact` ([`region_map`]) or `brute-force` ([`region_map_brute`]).
    pub method: String,
    /// (3-8) = (3-11) over the grid (independent of the coupling).
    pub passes_3_8: bool,
    /// (3-9) = (3-12) over the grid (independent of the coupling).
    pub passes_3_9: bool,
    /// (3-37) holds at every frequency, per point.
    pub mask_3_37: Vec<bool>,
    /// (3-13) holds at every frequency, per point.
    pub mask_3_13: Vec<bool>,
    /// `1 − max_ω ρ` per point, ρ the utilization of (3-13) (equal to (3-37)'s here):
    /// ≥ 0 iff (3-13) holds; the coupling can be scaled by `1/(1 − margin)` before it
    /// fails. `None`: fails at a frequency where no scale helps (JSON `null`).
    pub worst_margin: Vec<Option<f64>>,
    /// Points that are passive ((3-8), (3-9), (3-37)); here also the unconditionally
    /// stable ones.
    pub pass_count: usize,
    /// Exact extent of the region over the same frequency grid.
    pub bounds: RegionBounds,
}

impl RegionMap {
    fn assemble(
        slabs: &Slabs,
        axes: &RegionAxes,
        method: &str,
        mask_3_37: Vec<bool>,
        mask_3_13: Vec<bool>,
        worst_margin: Vec<Option<f64>>,
    ) -> RegionMap {
        let diag = slabs.passes_3_8 && slabs.passes_3_9;
        let pass_count = if diag {
            mask_3_37.iter().filter(|&&m| m).count()
        } else {
            0
        };
        RegionMap {
            ke_n_per_m: axes.ke_n_per_m.clone(),
            be_n_s_per_m: axes.be_n_s_per_m.clone(),
            grid: slabs.grid.clone(),
            omega_count: slabs.omega_count,
            method: method.to_string(),
            passes_3_8: slabs.passes_3_8,
            passes_3_9: slabs.passes_3_9,
            mask_3_37,
            mask_3_13,
            worst_margin,
            pass_count,
            bounds: slabs.bounds(),
        }
    }

    /// Row-major index of `(Ke[i_ke], be[i_be])`.
    pub fn index(&self, i_ke: usize, i_be: usize) -> usize {
        i_ke * self.be_n_s_per_m.len() + i_be
    }

    /// Passivity ((3-8), (3-9), (3-37)) at point `i`.
    pub fn passive(&self, i: usize) -> bool {
        self.passes_3_8 && self.passes_3_9 && self.mask_3_37[i]
    }

    /// Unconditional stability ((3-11), (3-12), (3-13)) at point `i`.
    pub fn unconditionally_stable(&self, i: usize) -> bool {
        self.passes_3_8 && self.passes_3_9 && self.mask_3_13[i]
    }
}

/// The map of `two_port` over `grid` and `axes` by the exact slab method (fast: the
/// fine grid on the Figure 3-6 axes takes well under a second).
pub fn region_map(
    two_port: &TwoPort,
    grid: &FrequencyGrid,
    axes: &RegionAxes,
) -> Result<RegionMap, PassivityError> {
    Slabs::new(two_port, grid)?.map(axes)
}

/// The same map by evaluating [`evaluate`] at every point and frequency
/// (`O(N_Ke·N_be·N_ω)`): the independent check of [`region_map`].
pub fn region_map_brute(
    two_port: &TwoPort,
    grid: &FrequencyGrid,
    axes: &RegionAxes,
) -> Result<RegionMap, PassivityError> {
    check_axis("Ke", &axes.ke_n_per_m)?;
    check_axis("be", &axes.be_n_s_per_m)?;
    let samples = two_port.samples(grid)?;
    let slabs = Slabs::from_samples(&grid.name, &samples);
    let n = axes.len();
    let (mut m37, mut m13, mut margin) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for &ke in &axes.ke_n_per_m {
        for &be in &axes.be_n_s_per_m {
            let c = Coupling { ke, be };
            let (mut p37, mut p13, mut rho) = (true, true, Some(0.0f64));
            for s in &samples {
                let v = evaluate(&s.matrix(c, c));
                p37 &= v.passes_3_37();
                p13 &= v.passes_3_13();
                rho = match (rho, v.utilization_3_13) {
                    (Some(a), Some(b)) => Some(a.max(b)),
                    _ => None,
                };
            }
            m37.push(p37);
            m13.push(p13);
            margin.push(rho.map(|r| 1.0 - r));
        }
    }
    Ok(RegionMap::assemble(
        &slabs,
        axes,
        "brute-force",
        m37,
        m13,
        margin,
    ))
}

/// The exact extent of the region of `two_port` over `grid`.
pub fn region_bounds(
    two_port: &TwoPort,
    grid: &FrequencyGrid,
) -> Result<RegionBounds, PassivityError> {
    Ok(Slabs::new(two_port, grid)?.bounds())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passivity::immittance::TwoPortOptions;
    use crate::plant::PlantSpec;
    use proptest::prelude::*;

    fn tp(axis: Axis) -> TwoPort {
        TwoPort::from_plant(&PlantSpec::Thesis(axis), axis, TwoPortOptions::THESIS).unwrap()
    }

    fn assert_maps_agree(a: &RegionMap, b: &RegionMap) {
        assert_eq!(a.mask_3_37.len(), b.mask_3_37.len());
        let mut differ = 0;
        for i in 0..a.mask_3_37.len() {
            let (ma, mb) = (a.worst_margin[i], b.worst_margin[i]);
            match (ma, mb) {
                (Some(x), Some(y)) => {
                    assert!(
                        (x - y).abs() < 1e-9 * (1.0 + x.abs()),
                        "margin {i}: {x} vs {y}"
                    );
                    if a.mask_3_13[i] != b.mask_3_13[i] || a.mask_3_37[i] != b.mask_3_37[i] {
                        assert!(x.abs() < 1e-9, "mask differs at {i} away from the boundary");
                        differ += 1;
                    }
                }
                (None, None) => assert!(!a.mask_3_13[i] && !b.mask_3_13[i]),
                _ => panic!("margin {i}: {ma:?} vs {mb:?}"),
            }
        }
        assert!(differ <= 2, "{differ} boundary points differ");
        assert_eq!(
            b.mask_3_13,
            b.mask_3_37.clone(),
            "brute force: (3-13) ≠ (3-37)"
        );
    }

    #[test]
    fn exact_and_brute_force_agree_on_the_coarse_grid() {
        let axes = RegionAxes::linspace(1400.0, 10.0, 25.0, 0.25).unwrap();
        let g = FrequencyGrid::thesis_coarse();
        let a = region_map(&tp(Axis::X), &g, &axes).unwrap();
        let b = region_map_brute(&tp(Axis::X), &g, &axes).unwrap();
        assert_maps_agree(&a, &b);
        assert!(a.pass_count > 100 && a.pass_count < axes.len());
    }

    #[test]
    fn exact_and_brute_force_agree_on_the_fine_grid() {
        let axes = RegionAxes::linspace(30.0, 0.5, 20.0, 0.25).unwrap();
        let g = FrequencyGrid::fine();
        for axis in [Axis::X, Axis::Z] {
            let a = region_map(&tp(axis), &g, &axes).unwrap();
            let b = region_map_brute(&tp(axis), &g, &axes).unwrap();
            assert_maps_agree(&a, &b);
            assert!(a.pass_count > 10);
        }
    }

    #[test]
    fn bounds_are_tight() {
        let s = Slabs::new(&tp(Axis::X), &FrequencyGrid::thesis_coarse()).unwrap();
        let b = s.bounds();
        let (k, be) = (b.ke_max_n_per_m.unwrap(), b.be_at_ke_max_n_s_per_m.unwrap());
        assert!((s.utilization(k, be).unwrap() - 1.0).abs() < 1e-6);
        assert!(s.be_interval(k * (1.0 + 1e-9)).is_none_or(|(_, u)| u < 0.0));
        let bm = b.be_max_n_s_per_m.unwrap();
        let kb = b.ke_at_be_max_n_per_m.unwrap();
        assert!((s.utilization(kb, bm).unwrap() - 1.0).abs() < 1e-9);
        for dk in [-1.0, 1.0] {
            let u = s.be_interval(kb + dk).map_or(f64::NEG_INFINITY, |(_, u)| u);
            assert!(u <= bm + 1e-9);
        }
    }

    #[test]
    fn fine_grid_bounds_are_converged() {
        let fine = region_bounds(&tp(Axis::X), &FrequencyGrid::fine()).unwrap();
        let finer = region_bounds(
            &tp(Axis::X),
            &FrequencyGrid::fine_with(1e-7, 1000, 20000).unwrap(),
        )
        .unwrap();
        let rel = |a: Option<f64>, b: Option<f64>| ((a.unwrap() - b.unwrap()) / b.unwrap()).abs();
        assert!(rel(fine.ke_max_n_per_m, finer.ke_max_n_per_m) < 1e-6);
        assert!(rel(fine.be_max_n_s_per_m, finer.be_max_n_s_per_m) < 1e-6);
        assert!(rel(fine.be_max_at_ke0_n_s_per_m, finer.be_max_at_ke0_n_s_per_m) < 1e-6);
    }

    #[test]
    fn a_negative_diagonal_fails_everywhere() {
        let s = ImmittanceSample {
            omega_rad_per_sample: 1.0,
            g11: nalgebra::Complex::new(-0.1, 0.0),
            g22: nalgebra::Complex::new(0.1, 0.0),
            a: nalgebra::Complex::new(0.01, 0.0),
            ac: nalgebra::Complex::new(0.0, 0.0),
        };
        let sl = Slabs::from_samples("one", &[s]);
        assert!(!sl.passes_3_8);
        assert_eq!(sl.utilization(0.0, 0.0), None);
        let m = sl
            .map(&RegionAxes::linspace(1.0, 1.0, 1.0, 1.0).unwrap())
            .unwrap();
        assert_eq!(m.pass_count, 0);
        assert!(m.worst_margin.iter().all(|m| m.is_none()));
        assert_eq!(sl.bounds().ke_max_n_per_m, None);
    }

    #[test]
    fn bad_axes_are_errors() {
        assert!(RegionAxes::new(vec![], vec![1.0]).is_err());
        assert!(RegionAxes::new(vec![1.0, 1.0], vec![1.0]).is_err());
        assert!(RegionAxes::new(vec![1.0], vec![f64::NAN]).is_err());
        assert!(RegionAxes::linspace(10.0, 0.0, 1.0, 1.0).is_err());
        assert!(RegionAxes::linspace(-1.0, 1.0, 1.0, 1.0).is_err());
        let a = RegionAxes::thesis_figure(Axis::X);
        assert_eq!((a.ke_n_per_m.len(), a.be_n_s_per_m.len()), (1401, 251));
        assert!((a.be_n_s_per_m[250] - 25.0).abs() < 1e-12);
    }

    proptest! {
        /// The slab utilization equals the general Llewellyn utilization for any
        /// coupling and frequency (g12 = g21 reduces (3-13) to a slab).
        #[test]
        fn slab_equals_general_criterion(
            ke in -2000.0f64..2000.0, be in -40.0f64..40.0, w in 1e-5f64..3.1,
            axis in prop::sample::select(vec![Axis::X, Axis::Y, Axis::Z]),
        ) {
            let t = tp(axis);
            let s = t.sample(w).unwrap();
            let sl = Slabs::from_samples("one", &[s]);
            let c = Coupling { ke, be };
            let v = evaluate(&s.matrix(c, c));
            let u = sl.utilization(ke, be).unwrap();
            let g = v.utilization_3_13.unwrap();
            prop_assert!((u - g).abs() <= 1e-9 * (1.0 + g), "{} vs {}", u, g);
            let p = v.utilization_3_37.unwrap();
            prop_assert!((u - p).abs() <= 1e-9 * (1.0 + p), "{} vs {}", u, p);
        }
    }
}
