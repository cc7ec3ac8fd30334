//! The Jury stability test (thesis 4-46..4-50) with an explicit numerical tolerance.
//!
//! For `D(z) = b_n zⁿ + … + b_0` with `b_n > 0` (the polynomial is negated first if
//! needed), all roots lie strictly inside the unit circle iff
//! 1. `D(1) > 0`,
//! 2. `(−1)ⁿ D(−1) > 0`,
//! 3. `|b_0| < b_n`, and on every reduced row `|r_0| > |r_{last}|`, where the rows are
//!    built by the determinants (4-47): `c_i = b_0 b_i − b_n b_{n−i}`, and so on.
//!
//! **Tolerance.** Each test compares two quantities `p > q`. We call a test *tight*
//! when `|p − q| ≤ tol · scale`, where `scale` is the size of the numbers involved
//! (the coefficient 1-norm for `D(±1)`, `max(|p|, |q|)` for the row tests) and
//! `tol` is [`JURY_REL_TOL`] = 1e-9. A tight test means a root on (or within
//! about `tol` of) the unit circle: the verdict is then **marginal**, never a
//! coin-flip between stable and unstable. Example: Ke = 0 makes `D(1) = 0` exactly
//! (a root at z = 1), and the verdict is marginal.

use crate::lti::Poly;
use serde::{Deserialize, Serialize};

/// Relative tolerance of each Jury comparison (see module docs).
pub const JURY_REL_TOL: f64 = 1e-9;

/// Stability verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// All roots strictly inside the unit circle.
    Stable,
    /// A root on the unit circle (within tolerance).
    Marginal,
    /// A root outside the unit circle.
    Unstable,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Stable => "stable",
            Verdict::Marginal => "marginal",
            Verdict::Unstable => "unstable",
        })
    }
}

/// The outcome of the Jury test with its table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JuryResult {
    /// The verdict.
    pub verdict: Verdict,
    /// `D(1)` of the normalised polynomial.
    pub d_at_1: f64,
    /// `(−1)ⁿ D(−1)`.
    pub d_at_minus_1_signed: f64,
    /// The rows `[b…], [c…], [d…], …` (each in the thesis order `r_0 … r_last`).
    pub rows: Vec<Vec<f64>>,
    /// Human-readable reason for a non-stable verdict (first failing test).
    pub reason: Option<String>,
}

/// Compares `p > q` with tolerance: Some(true) strictly, Some(false) strictly
/// violated, None tight.
fn cmp_tol(p: f64, q: f64, scale: f64, tol: f64) -> Option<bool> {
    let s = scale.max(f64::MIN_POSITIVE);
    if (p - q).abs() <= tol * s {
        None
    } else {
        Some(p > q)
    }
}

/// Runs the Jury test on `p` with the default tolerance.
pub fn jury(p: &Poly) -> JuryResult {
    jury_with_tol(p, JURY_REL_TOL)
}

/// Runs the Jury test on `p` with relative tolerance `tol`.
pub fn jury_with_tol(p: &Poly, tol: f64) -> JuryResult {
    let n = p.degree();
    let p = if p.leading() < 0.0 {
        p.scale(-1.0)
    } else {
        p.clone()
    };
    let b = p.coeffs().to_vec(); // ascending: b[0] = b_0
    let d1 = p.eval(1.0);
    let dm1 = if n.is_multiple_of(2) {
        p.eval(-1.0)
    } else {
        -p.eval(-1.0)
    };
    let norm = p.l1_norm();
    let mut res = JuryResult {
        verdict: Verdict::Stable,
        d_at_1: d1,
        d_at_minus_1_signed: dm1,
        rows: vec![b.clone()],
        reason: None,
    };
    if n == 0 {
        return res;
    }
    let mut marginal: Option<String> = None;
    let mut fail = |res: &mut JuryResult, ok: Option<bool>, what: String| -> bool {
        match ok {
            Some(true) => false,
            Some(false) => {
                res.verdict = Verdict::Unstable;
                res.reason = Some(what);
                true
            }
            None => {
                if marginal.is_none() {
                    marginal = Some(format!(
                        "{what} holds only with equality (within tolerance)"
                    ));
                }
                false
            }
        }
    };
    if fail(
        &mut res,
        cmp_tol(d1, 0.0, norm, tol),
        format!("D(1) = {d1:e} > 0 fails"),
    ) {
        return res;
    }
    if fail(
        &mut res,
        cmp_tol(dm1, 0.0, norm, tol),
        format!("(-1)^n D(-1) = {dm1:e} > 0 fails"),
    ) {
        return res;
    }
    // Row tests. Start: |b_0| < b_n.
    let mut row = b;
    let mut level = 0;
    loop {
        let m = row.len() - 1;
        let (first, last) = if level == 0 {
            (row[m].abs(), row[0].abs())
        } else {
            (row[0].abs(), row[m].abs())
        };
        let what = if level == 0 {
            "|b_0| < |b_n|".to_string()
        } else {
            format!("row {level}: |r_0| > |r_{m}|")
        };
        if fail(&mut res, cmp_tol(first, last, first.max(last), tol), what) {
            return res;
        }
        if m <= 2 {
            break;
        }
        // Next row (4-47): r'_i = |r_0 r_{m-i}; r_m r_i| = r_0 r_i − r_m r_{m−i}.
        // The first row (ascending b) uses the same rule.
        let next: Vec<f64> = (0..m)
            .map(|i| row[0] * row[i] - row[m] * row[m - i])
            .collect();
        res.rows.push(next.clone());
        row = next;
        level += 1;
    }
    if let Some(m) = marginal {
        res.verdict = Verdict::Marginal;
        res.reason = Some(m);
    }
    res
}

/// Verdict from the roots with the same meaning of "marginal": `|ρ − 1| ≤ tol`.
pub fn roots_verdict(max_modulus: f64, tol: f64) -> Verdict {
    if (max_modulus - 1.0).abs() <= tol {
        Verdict::Marginal
    } else if max_modulus < 1.0 {
        Verdict::Stable
    } else {
        Verdict::Unstable
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Complex;

    fn poly_from_real_roots(r: &[f64]) -> Poly {
        Poly::from_roots(&r.iter().map(|&x| Complex::new(x, 0.0)).collect::<Vec<_>>())
    }

    #[test]
    fn simple_cases() {
        assert_eq!(
            jury(&poly_from_real_roots(&[0.5, -0.3, 0.9])).verdict,
            Verdict::Stable
        );
        assert_eq!(
            jury(&poly_from_real_roots(&[0.5, 1.2])).verdict,
            Verdict::Unstable
        );
        assert_eq!(
            jury(&poly_from_real_roots(&[0.5, 1.0])).verdict,
            Verdict::Marginal
        );
        assert_eq!(
            jury(&poly_from_real_roots(&[-1.0, 0.2, 0.1])).verdict,
            Verdict::Marginal
        );
    }

    #[test]
    fn complex_pair_on_circle_is_marginal() {
        let r = [
            Complex::from_polar(1.0, 0.7),
            Complex::from_polar(1.0, -0.7),
            Complex::new(0.3, 0.0),
            Complex::new(-0.2, 0.0),
        ];
        assert_eq!(jury(&Poly::from_roots(&r)).verdict, Verdict::Marginal);
    }

    #[test]
    fn negative_leading_coefficient_is_normalised() {
        let p = poly_from_real_roots(&[0.5, 0.2]).scale(-3.0);
        assert_eq!(jury(&p).verdict, Verdict::Stable);
    }
}
