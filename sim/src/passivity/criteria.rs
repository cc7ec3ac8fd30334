//! Passivity and unconditional stability of one immittance matrix at one frequency.
//!
//! * Passivity (positive realness, (3-7)) refined as (3-8)..(3-10):
//!   `Re g11 ≥ 0`, `Re g22 ≥ 0`, `Re g11 Re g22 − |g12 + g21*|²/4 ≥ 0`.
//!   The thesis writes the last one out as (3-37),
//!   `Re g11 Re g22 − ¼{[Re g21 + Re g12]² + [Im g21 − Im g12]²} ≥ 0`, which is the
//!   same expression. (§3.5.6 introduces (3-37) as a simplification "for (3-13)";
//!   it is (3-10), the section's title. The two coincide when `g12 = g21`, see
//!   [`super::immittance`].)
//! * Llewellyn's unconditional stability (3-11)..(3-13): `Re g11 ≥ 0`, `Re g22 ≥ 0`,
//!   `2 Re g11 Re g22 − Re(g12 g21) − |g12 g21| ≥ 0`.
//!
//! Besides the signed quantities we report two scale-free numbers:
//! * Llewellyn's `η = (2 Re g11 Re g22 − Re(g12 g21))/|g12 g21|` (Adams & Hannaford's
//!   form; (3-13) ⟺ `η ≥ 1` when `g12 g21 ≠ 0`);
//! * the **utilization** `ρ = √(X/Y)` with `Y = Re g11 Re g22` and `X` the
//!   cross-term (`(Re(g12 g21) + |g12 g21|)/2` for (3-13), `|g12 + g21*|²/4` for
//!   (3-37)); the criterion holds iff `ρ ≤ 1`. `ρ` is homogeneous of degree 1 in
//!   `(Ke, be)`: scaling the coupling by `1/ρ` puts it on the boundary at this
//!   frequency. Conventions: `X = Y = 0` gives `ρ = 0` (both sides vanish, no
//!   constraint; this is `ω = 0` for the PHANToM); `Y < 0`, or `Y = 0 < X`, gives
//!   `None` (the criterion fails for that coupling and no finite scale mends it).
//!
//! `Re p + |p|` (for `p = g12 g21`) is computed as `(Im p)²/(|p| − Re p)` when
//! `Re p < 0`: at low frequency `p` is almost a negative real and the plain sum would
//! cancel to rounding noise.

use super::immittance::ImmittanceMatrix;
use nalgebra::Complex;
use serde::{Deserialize, Serialize};

/// The criteria evaluated at one frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CriteriaValues {
    /// `Re g11`, (m/s)/N: (3-8) = (3-11) hold iff ≥ 0.
    pub re_g11: f64,
    /// `Re g22`, (m/s)/N: (3-9) = (3-12) hold iff ≥ 0.
    pub re_g22: f64,
    /// `Re g11 Re g22 − |g12 + g21*|²/4`, (m/s)²/N²: (3-37) holds iff ≥ 0.
    pub cross_3_37: f64,
    /// `2 Re g11 Re g22 − Re(g12 g21) − |g12 g21|`, (m/s)²/N²: (3-13) holds iff ≥ 0.
    pub llewellyn_3_13: f64,
    /// Llewellyn's `η`; `None` when `g12 g21 = 0`.
    pub eta: Option<f64>,
    /// Utilization `ρ` of (3-37) (see module docs); `None` = fails at any scale.
    pub utilization_3_37: Option<f64>,
    /// Utilization `ρ` of (3-13) (see module docs); `None` = fails at any scale.
    pub utilization_3_13: Option<f64>,
}

impl CriteriaValues {
    /// (3-8) / (3-11).
    pub fn passes_3_8(&self) -> bool {
        self.re_g11 >= 0.0
    }

    /// (3-9) / (3-12).
    pub fn passes_3_9(&self) -> bool {
        self.re_g22 >= 0.0
    }

    /// (3-37), i.e. (3-10).
    pub fn passes_3_37(&self) -> bool {
        self.cross_3_37 >= 0.0
    }

    /// (3-13).
    pub fn passes_3_13(&self) -> bool {
        self.llewellyn_3_13 >= 0.0
    }

    /// Passivity at this frequency: (3-8), (3-9) and (3-37).
    pub fn passive(&self) -> bool {
        self.passes_3_8() && self.passes_3_9() && self.passes_3_37()
    }

    /// Unconditional stability at this frequency: (3-11), (3-12) and (3-13).
    pub fn unconditionally_stable(&self) -> bool {
        self.passes_3_8() && self.passes_3_9() && self.passes_3_13()
    }
}

/// `Re p + |p| ≥ 0`, without cancellation when `p` is close to a negative real.
pub fn re_plus_abs(p: Complex<f64>) -> f64 {
    let m = p.norm();
    if p.re >= 0.0 {
        p.re + m
    } else if m - p.re > 0.0 {
        p.im * p.im / (m - p.re)
    } else {
        0.0
    }
}

/// Utilization `√(x/y)` of a criterion `y ≥ x` with `x ≥ 0` (module docs).
pub fn utilization(x: f64, y: f64) -> Option<f64> {
    if y > 0.0 {
        Some((x / y).sqrt())
    } else if y == 0.0 && x == 0.0 {
        Some(0.0)
    } else {
        None
    }
}

/// Evaluates (3-8), (3-9), (3-37) and (3-11)..(3-13) on one matrix.
pub fn evaluate(m: &ImmittanceMatrix) -> CriteriaValues {
    let r1 = m.g11.re;
    let r2 = m.g22.re;
    let y = r1 * r2;
    let s = m.g12 + m.g21.conj();
    let x_p = 0.25 * s.norm_sqr();
    let p = m.g12 * m.g21;
    let rpa = re_plus_abs(p);
    let mag = p.norm();
    CriteriaValues {
        re_g11: r1,
        re_g22: r2,
        cross_3_37: y - x_p,
        llewellyn_3_13: 2.0 * y - rpa,
        eta: (mag > 0.0).then(|| (2.0 * y - p.re) / mag),
        utilization_3_37: utilization(x_p, y),
        utilization_3_13: utilization(0.5 * rpa, y),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn c(re: f64, im: f64) -> Complex<f64> {
        Complex::new(re, im)
    }

    #[test]
    fn reciprocal_case_makes_3_13_twice_3_37() {
        let m = ImmittanceMatrix {
            g11: c(0.07, 0.01),
            g12: c(-0.03, 0.05),
            g21: c(-0.03, 0.05),
            g22: c(0.06, -0.02),
        };
        let v = evaluate(&m);
        assert!((v.llewellyn_3_13 - 2.0 * v.cross_3_37).abs() < 1e-17);
        let (u1, u2) = (v.utilization_3_13.unwrap(), v.utilization_3_37.unwrap());
        assert!((u1 - u2).abs() < 1e-15);
        assert!((u1 - 0.03 / (0.07f64 * 0.06).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn zero_coupling_passes_with_infinite_eta() {
        let z = c(0.0, 0.0);
        let v = evaluate(&ImmittanceMatrix {
            g11: c(0.01, 0.3),
            g12: z,
            g21: z,
            g22: c(0.02, 0.0),
        });
        assert!(v.passive() && v.unconditionally_stable());
        assert_eq!(v.eta, None);
        assert_eq!(v.utilization_3_13, Some(0.0));
        let v = evaluate(&ImmittanceMatrix {
            g11: z,
            g12: z,
            g21: z,
            g22: z,
        });
        assert!(v.passive());
        assert_eq!(v.utilization_3_37, Some(0.0));
        let v = evaluate(&ImmittanceMatrix {
            g11: c(-0.01, 0.0),
            g12: z,
            g21: z,
            g22: c(0.02, 0.0),
        });
        assert!(!v.passive() && !v.unconditionally_stable());
        assert_eq!(v.utilization_3_13, None);
    }

    #[test]
    fn re_plus_abs_is_accurate_near_the_negative_axis() {
        let p = c(-1.0, 1e-9);
        // exact: |p| + Re p = 1e-18 / (|p| − Re p) ≈ 5e-19
        assert!((re_plus_abs(p) - 5e-19).abs() < 1e-30);
        assert_eq!(re_plus_abs(c(-2.0, 0.0)), 0.0);
        assert_eq!(re_plus_abs(c(3.0, 4.0)), 8.0);
    }

    proptest! {
        /// Llewellyn's criterion is equivalent to η ≥ 1 when Re g11, Re g22 > 0
        /// and g12 g21 ≠ 0, and to utilization ≤ 1.
        #[test]
        fn eta_and_utilization_agree_with_3_13(
            r1 in 1e-3f64..1.0, r2 in 1e-3f64..1.0,
            a in -1.0f64..1.0, b in -1.0f64..1.0, cc in -1.0f64..1.0, d in -1.0f64..1.0,
        ) {
            let m = ImmittanceMatrix { g11: c(r1, 0.3), g12: c(a, b), g21: c(cc, d), g22: c(r2, -0.1) };
            let v = evaluate(&m);
            let scale = 2.0 * r1 * r2 + (m.g12 * m.g21).norm();
            prop_assume!(v.llewellyn_3_13.abs() > 1e-9 * scale);
            let eta = v.eta.unwrap();
            prop_assert_eq!(v.passes_3_13(), eta >= 1.0);
            prop_assert_eq!(v.passes_3_13(), v.utilization_3_13.unwrap() <= 1.0);
            prop_assert_eq!(v.passes_3_37(), v.utilization_3_37.unwrap() <= 1.0);
        }

        /// The passivity condition (3-37) implies Llewellyn's (3-13) (a passive
        /// two-port is unconditionally stable), and they coincide when g12 = g21.
        #[test]
        fn passivity_implies_unconditional_stability(
            r1 in 0.0f64..1.0, r2 in 0.0f64..1.0,
            a in -1.0f64..1.0, b in -1.0f64..1.0, cc in -1.0f64..1.0, d in -1.0f64..1.0,
        ) {
            let m = ImmittanceMatrix { g11: c(r1, 0.0), g12: c(a, b), g21: c(cc, d), g22: c(r2, 0.5) };
            let v = evaluate(&m);
            if v.cross_3_37 > 1e-12 {
                prop_assert!(v.llewellyn_3_13 >= 0.0);
            }
            let s = ImmittanceMatrix { g21: m.g12, ..m };
            let v = evaluate(&s);
            prop_assert!((v.llewellyn_3_13 - 2.0 * v.cross_3_37).abs() <= 1e-12);
        }
    }
}
