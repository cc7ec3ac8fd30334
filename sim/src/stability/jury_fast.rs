//! The Jury test without allocation, for maps over millions of points.
//!
//! Same rules and the same tolerance semantics as [`super::jury`] (see its module
//! docs), on a coefficient slice and a stack buffer; no table is kept. A property
//! test checks that both give the same verdict.

use super::jury::{Verdict, JURY_REL_TOL};

/// Largest degree handled on the stack; higher degrees use [`super::jury`].
pub const MAX_FAST_DEGREE: usize = 63;

#[inline]
fn tight(p: f64, q: f64, scale: f64, tol: f64) -> Option<bool> {
    let s = scale.max(f64::MIN_POSITIVE);
    if (p - q).abs() <= tol * s {
        None
    } else {
        Some(p > q)
    }
}

/// Jury verdict of the polynomial with ascending coefficients `asc` (trailing zero
/// leading coefficients are ignored) with the default tolerance [`JURY_REL_TOL`].
pub fn jury_verdict(asc: &[f64]) -> Verdict {
    jury_verdict_with_tol(asc, JURY_REL_TOL)
}

/// [`jury_verdict`] with tolerance `tol`.
pub fn jury_verdict_with_tol(asc: &[f64], tol: f64) -> Verdict {
    let mut len = asc.len();
    while len > 1 && asc[len - 1] == 0.0 {
        len -= 1;
    }
    if len == 0 {
        return Verdict::Stable;
    }
    let n = len - 1;
    if n > MAX_FAST_DEGREE {
        return super::jury::jury_with_tol(&crate::lti::Poly::new(asc.to_vec()), tol).verdict;
    }
    let sign = if asc[n] < 0.0 { -1.0 } else { 1.0 };
    let mut row = [0.0f64; MAX_FAST_DEGREE + 1];
    let mut norm = 0.0;
    let mut d1 = 0.0;
    let mut dm1 = 0.0;
    for i in 0..=n {
        let b = sign * asc[i];
        row[i] = b;
        norm += b.abs();
        d1 += b;
        dm1 += if i % 2 == 0 { b } else { -b };
    }
    if n == 0 {
        return Verdict::Stable;
    }
    if n % 2 == 1 {
        dm1 = -dm1;
    }
    let mut marginal = false;
    for ok in [tight(d1, 0.0, norm, tol), tight(dm1, 0.0, norm, tol)] {
        match ok {
            Some(true) => {}
            Some(false) => return Verdict::Unstable,
            None => marginal = true,
        }
    }
    let mut m = n;
    let mut level = 0;
    loop {
        let (first, last) = if level == 0 {
            (row[m].abs(), row[0].abs())
        } else {
            (row[0].abs(), row[m].abs())
        };
        match tight(first, last, first.max(last), tol) {
            Some(true) => {}
            Some(false) => return Verdict::Unstable,
            None => marginal = true,
        }
        if m <= 2 {
            break;
        }
        // r'_i = r_0 r_i − r_m r_{m−i}, in place: r'_i needs r_i and r_{m−i}; pairs
        // (i, m−i) are updated together from their old values.
        let (r0, rm) = (row[0], row[m]);
        let mut i = 0;
        let mut j = m;
        while i <= j {
            let (a, b) = (row[i], row[j]);
            row[i] = r0 * a - rm * b;
            if i != j {
                row[j] = r0 * b - rm * a;
            }
            i += 1;
            j -= 1;
        }
        m -= 1;
        level += 1;
    }
    if marginal {
        Verdict::Marginal
    } else {
        Verdict::Stable
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Poly;
    use crate::stability::jury;
    use proptest::prelude::*;

    proptest! {
        /// Same verdict as the table-keeping Jury test on random polynomials,
        /// including ones built from roots near the unit circle.
        #[test]
        fn agrees_with_jury(c in proptest::collection::vec(-3.0f64..3.0, 2..9),
                            roots in proptest::collection::vec(0.5f64..1.5, 1..6)) {
            let p = Poly::new(c.clone());
            prop_assert_eq!(jury_verdict(p.coeffs()), jury(&p).verdict, "{:?}", c);
            let q = Poly::from_roots(
                &roots.iter().map(|&r| nalgebra::Complex::new(r, 0.0)).collect::<Vec<_>>(),
            );
            prop_assert_eq!(jury_verdict(q.coeffs()), jury(&q).verdict, "{:?}", roots);
        }
    }

    #[test]
    fn known_cases() {
        // (z − 0.5)(z + 0.3): stable; (z − 1)(z − 0.5): marginal; (z − 1.2): unstable.
        assert_eq!(jury_verdict(&[-0.15, -0.2, 1.0]), Verdict::Stable);
        assert_eq!(jury_verdict(&[0.5, -1.5, 1.0]), Verdict::Marginal);
        assert_eq!(jury_verdict(&[-1.2, 1.0]), Verdict::Unstable);
        // Trailing zeros are ignored; a negated polynomial has the same verdict.
        assert_eq!(jury_verdict(&[-0.15, -0.2, 1.0, 0.0]), Verdict::Stable);
        assert_eq!(jury_verdict(&[0.15, 0.2, -1.0]), Verdict::Stable);
    }
}
