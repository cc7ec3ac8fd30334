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
    let asc = &asc[..len];
    // Fixed-size rows per degree: the loops below get constant bounds and the row
    // buffer is no larger than needed. Same operations in the same order for every
    // size, so the verdicts do not depend on which arm runs.
    match n {
        1 => verdict_core::<2>(asc, 1, tol),
        2 => verdict_core::<3>(asc, 2, tol),
        3 => verdict_core::<4>(asc, 3, tol),
        4 => verdict_core::<5>(asc, 4, tol),
        5 => verdict_core::<6>(asc, 5, tol),
        6 => verdict_core::<7>(asc, 6, tol),
        7 => verdict_core::<8>(asc, 7, tol),
        8 => verdict_core::<9>(asc, 8, tol),
        9..=15 => verdict_core::<16>(asc, n, tol),
        _ => verdict_core::<{ MAX_FAST_DEGREE + 1 }>(asc, n, tol),
    }
}

/// The test proper on `asc[..=n]` (`n < CAP`).
///
/// The current row `r_0 … r_m` is kept twice, forwards (`row[i] = r_i`) and
/// reversed (`rev[i] = r_{m−i}`), so the reduction `r'_i = r_0 r_i − r_m r_{m−i}`
/// reads only constant lanes and the rows stay in registers: `row'[i] = r_0 row[i]
/// − r_m rev[i]` and `rev'[i] = r'_{m−1−i} = r_0 rev[i+1] − r_m row[i+1]`, the same
/// products and difference as the forward formula, so the same bits. Lanes above
/// `m` hold leftovers that are never read.
#[inline(always)]
fn verdict_core<const CAP: usize>(asc: &[f64], n: usize, tol: f64) -> Verdict {
    let sign = if asc[n] < 0.0 { -1.0 } else { 1.0 };
    let mut row = [0.0f64; CAP];
    let mut rev = [0.0f64; CAP];
    let mut norm = 0.0;
    let mut d1 = 0.0;
    let mut dm1 = 0.0;
    for i in 0..=n {
        let b = sign * asc[i];
        row[i] = b;
        rev[n - i] = b;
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
            (rev[0].abs(), row[0].abs())
        } else {
            (row[0].abs(), rev[0].abs())
        };
        match tight(first, last, first.max(last), tol) {
            Some(true) => {}
            Some(false) => return Verdict::Unstable,
            None => marginal = true,
        }
        if m <= 2 {
            break;
        }
        let (r0, rm) = (row[0], rev[0]);
        let (old, old_rev) = (row, rev);
        for i in 0..CAP {
            row[i] = r0 * old[i] - rm * old_rev[i];
        }
        for i in 0..CAP - 1 {
            rev[i] = r0 * old_rev[i + 1] - rm * old[i + 1];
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
