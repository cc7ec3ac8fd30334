//! The stability verdict every caller uses, and the rule that picks the method.
//!
//! **Meaning.** Stable: every zero has modulus below `1 − tol`; unstable: some zero
//! has modulus above `1 + tol`; marginal: neither can be certified (a zero in the band
//! `1 − tol ≤ |z| ≤ 1 + tol`, or, rarely, an evaluation budget ran out — the reason
//! says which). `tol` = [`MARGINAL_TOL`] = 1e-9, the band the Jury tolerance and the
//! roots verdict have always used.
//!
//! **Rule.** 1. The f64 Jury table with its running error bound
//! ([`super::jury_checked`]): if every comparison is certain and none is tight, its
//! verdict stands (method [`Method::JuryF64`]). This is the fast path of the maps; at
//! the thesis's d = 1 nearly every point is decided here.
//! 2. Otherwise (a comparison tight or uncertain: typically a zero on the unit circle,
//! such as Ke = 0's zero at z = 1) the same checked table on the scaled polynomials
//! `P((1 − tol) z)` (stable ⇒ every zero below 1 − tol) and `P((1 + tol) z)` (not
//! stable ⇒ a zero at or beyond 1 + tol; stable ⇒ the zero is in the band: marginal),
//! with the scaling's rounding in the error bound (method [`Method::JuryF64Scaled`]).
//! 3. Otherwise the certified winding count ([`super::winding`]) on `|z| = 1 − tol`
//! (all n zeros inside ⇒ stable), then on `|z| = 1 + tol` (fewer than n inside ⇒
//! unstable); otherwise marginal (method [`Method::Winding`]).
//!
//! The Jury table loses its accuracy as the degree grows (each row squares the
//! coefficient scale and compounds rounding), so from d ≈ 10 ticks step 1 refuses
//! and step 2 decides; the winding count costs O(n) points of O(n) each.

use super::jury::Verdict;
use super::jury_checked::{jury_verdict_checked, jury_verdict_checked_scaled};
use super::winding::{default_budget, zeros_inside, CountError};
use serde::{Deserialize, Serialize};

/// Half-width of the marginal band around |z| = 1.
pub const MARGINAL_TOL: f64 = 1e-9;

/// Which method decided a verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The f64 Jury table, every comparison certified by its error bound.
    JuryF64,
    /// The checked f64 Jury table of the scaled polynomials `P((1 ∓ tol) z)`.
    JuryF64Scaled,
    /// The certified winding-number count on circles `1 ∓ tol`.
    Winding,
}

/// A verdict with its evidence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// The verdict.
    pub verdict: Verdict,
    /// The method that decided.
    pub method: Method,
    /// Degree of the polynomial.
    pub degree: usize,
    /// Certified: every zero has modulus below this (None if not established).
    pub rho_below: Option<f64>,
    /// Certified: some zero has modulus at least this (None if not established).
    pub rho_at_least: Option<f64>,
    /// Why the verdict is marginal, or which count settled it.
    pub reason: String,
}

/// The verdict alone (the maps' call).
#[inline]
pub fn verdict(asc: &[f64]) -> Verdict {
    if let Some(v) = jury_verdict_checked(asc, MARGINAL_TOL) {
        return v;
    }
    if let Some(d) = decide_scaled(asc, MARGINAL_TOL) {
        return d.verdict;
    }
    decide_winding(asc, MARGINAL_TOL).verdict
}

/// Step 2 of the rule: the checked table on `P((1 − tol) z)` and `P((1 + tol) z)`,
/// whose zeros sit ~tol from the unit circle when `P` has one on it, so the table's
/// comparisons are no longer tight. None when either is uncertain.
pub fn decide_scaled(asc: &[f64], tol: f64) -> Option<Decision> {
    let (r_in, r_out) = (1.0 - tol, 1.0 + tol);
    let inner = jury_verdict_checked_scaled(asc, r_in)?;
    let mk = |verdict, rho_below, rho_at_least, reason: String| Decision {
        verdict,
        method: Method::JuryF64Scaled,
        degree: trimmed_degree(asc),
        rho_below,
        rho_at_least,
        reason,
    };
    if inner == Verdict::Stable {
        return Some(mk(
            Verdict::Stable,
            Some(r_in),
            None,
            format!("all zeros inside |z| < {r_in}"),
        ));
    }
    Some(match jury_verdict_checked_scaled(asc, r_out)? {
        Verdict::Stable => mk(
            Verdict::Marginal,
            Some(r_out),
            Some(r_in),
            format!("a zero in the band {r_in} ≤ |z| < {r_out}"),
        ),
        _ => mk(
            Verdict::Unstable,
            None,
            Some(r_out),
            format!("a zero at |z| ≥ {r_out}"),
        ),
    })
}

/// The verdict with its evidence, by the rule of the module docs.
pub fn decide(asc: &[f64]) -> Decision {
    let degree = trimmed_degree(asc);
    match jury_verdict_checked(asc, MARGINAL_TOL) {
        Some(v) => Decision {
            verdict: v,
            method: Method::JuryF64,
            degree,
            rho_below: None,
            rho_at_least: None,
            reason: "every Jury comparison certain under its rounding-error bound".into(),
        },
        None => {
            decide_scaled(asc, MARGINAL_TOL).unwrap_or_else(|| decide_winding(asc, MARGINAL_TOL))
        }
    }
}

fn trimmed_degree(asc: &[f64]) -> usize {
    asc.iter().rposition(|&c| c != 0.0).unwrap_or(0)
}

/// The winding-count verdict alone (step 2 of the rule), with band half-width `tol`.
pub fn decide_winding(asc: &[f64], tol: f64) -> Decision {
    let n = trimmed_degree(asc);
    let budget = default_budget(n);
    let r_in = 1.0 - tol;
    let r_out = 1.0 + tol;
    let mk = |verdict, rho_below, rho_at_least, reason: String| Decision {
        verdict,
        method: Method::Winding,
        degree: n,
        rho_below,
        rho_at_least,
        reason,
    };
    let inner = zeros_inside(asc, r_in, budget);
    if let Ok(c) = inner {
        if c.inside == n {
            return mk(
                Verdict::Stable,
                Some(r_in),
                None,
                format!("all {n} zeros inside |z| < {r_in}"),
            );
        }
    }
    let inner_note = match inner {
        Ok(c) => format!("{} of {n} zeros inside |z| < {r_in}", c.inside),
        Err(e) => e.to_string(),
    };
    match zeros_inside(asc, r_out, budget) {
        Ok(c) if c.inside < n => mk(
            Verdict::Unstable,
            None,
            Some(r_out),
            format!("{} of {n} zeros outside |z| < {r_out}", n - c.inside),
        ),
        Ok(_) => mk(
            Verdict::Marginal,
            Some(r_out),
            inner.ok().map(|_| r_in),
            format!("a zero in the band {r_in} ≤ |z| ≤ {r_out} ({inner_note})"),
        ),
        Err(e @ CountError::Budget(_)) => mk(
            Verdict::Marginal,
            None,
            None,
            format!("undecided: {e} ({inner_note})"),
        ),
        Err(e) => mk(
            Verdict::Marginal,
            None,
            None,
            format!("a zero at the band's edge: {e} ({inner_note})"),
        ),
    }
}

/// A certified bracket `[lo, hi]` on the largest zero modulus ρ near the estimate
/// `rho_hint` (e.g. from the companion-matrix roots): `lo ≤ ρ < hi`, each end proven
/// by a winding count. None when the counts cannot establish both ends (e.g. ρ = 0 or
/// a zero on a trial circle).
pub fn rho_bracket(asc: &[f64], rho_hint: f64, rel: f64) -> Option<(f64, f64)> {
    let n = trimmed_degree(asc);
    if n == 0 || !(rho_hint.is_finite() && rho_hint > 0.0) {
        return None;
    }
    let budget = default_budget(n);
    let mut w = rel;
    for _ in 0..4 {
        let (lo, hi) = (rho_hint * (1.0 - w), rho_hint * (1.0 + w));
        let below = zeros_inside(asc, lo, budget).ok().map(|c| c.inside < n);
        let above = zeros_inside(asc, hi, budget).ok().map(|c| c.inside == n);
        if below == Some(true) && above == Some(true) {
            return Some((lo, hi));
        }
        w *= 10.0;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Poly;
    use crate::stability::jury;
    use nalgebra::Complex;
    use proptest::prelude::*;

    fn from_roots(r: &[Complex<f64>]) -> Vec<f64> {
        Poly::from_roots(r).coeffs().to_vec()
    }

    #[test]
    fn both_methods_say_no_when_they_should() {
        let stable = from_roots(&[
            Complex::new(0.5, 0.0),
            Complex::from_polar(0.99, 1.0),
            Complex::from_polar(0.99, -1.0),
        ]);
        let unstable = from_roots(&[
            Complex::new(0.5, 0.0),
            Complex::from_polar(1.01, 1.0),
            Complex::from_polar(1.01, -1.0),
        ]);
        let marginal = from_roots(&[Complex::new(0.5, 0.0), Complex::new(1.0, 0.0)]);
        for (p, v) in [
            (&stable, Verdict::Stable),
            (&unstable, Verdict::Unstable),
            (&marginal, Verdict::Marginal),
        ] {
            assert_eq!(decide(p).verdict, v, "{p:?}");
            assert_eq!(decide_winding(p, MARGINAL_TOL).verdict, v, "{p:?}");
            assert_eq!(verdict(p), v);
        }
        assert_eq!(decide(&marginal).method, Method::JuryF64Scaled);
        assert_eq!(
            decide_scaled(&marginal, MARGINAL_TOL).unwrap().verdict,
            Verdict::Marginal
        );
        assert_eq!(decide(&stable).method, Method::JuryF64);
    }

    /// z^d − 0.5 ± tiny: stable at every d up to 1000; the plain f64 table gets
    /// high degrees wrong, the decision does not.
    #[test]
    fn high_degree_delay_polynomials() {
        for d in [12usize, 50, 200, 1000] {
            let mut p = vec![0.0; d + 1];
            p[0] = -0.5;
            p[1] = 0.1;
            p[d] = 1.0;
            let dec = decide(&p);
            let rho = 0.6f64.powf(1.0 / d as f64); // |z|^d ≤ 0.6 bound: ρ < 0.6^(1/d) < 1
            assert_eq!(dec.verdict, Verdict::Stable, "d={d} {dec:?} (ρ < {rho})");
            p[0] = -1.2;
            assert_eq!(decide(&p).verdict, Verdict::Unstable, "d={d}");
        }
    }

    proptest! {
        /// The two methods never contradict each other: where the checked Jury
        /// decides, the winding count (band 1e-9) gives the same verdict or
        /// marginal; the plain table is compared too where its verdict is certain.
        #[test]
        fn methods_agree(c in proptest::collection::vec(-3.0f64..3.0, 2..12)) {
            let w = decide_winding(&c, MARGINAL_TOL).verdict;
            if let Some(v) = jury_verdict_checked(&c, MARGINAL_TOL) {
                prop_assert!(w == v || w == Verdict::Marginal, "{:?}: jury {:?} winding {:?}", c, v, w);
                prop_assert_eq!(jury(&Poly::new(c.clone())).verdict, v);
            }
        }
    }
}
