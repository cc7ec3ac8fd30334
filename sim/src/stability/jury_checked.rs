//! The allocation-free Jury test with a running rounding-error bound: it answers
//! only when every comparison it makes is certain for the given f64 polynomial.
//!
//! Each row entry `r'_i = r_0 r_i − r_m r_{m−i}` is computed from rounded inputs. With
//! `E` a bound on the absolute error of every entry of the current row and `M` a bound
//! on the exact entries' moduli, `a = |r̂_0| + |r̂_m|`:
//!
//! * error of the next row: `E' = E (a + 2M) + γ₂ a (M + E)` (propagated input error
//!   plus the rounding of one product difference, `γ₂ = 2u/(1 − 2u)`);
//! * size of the next row: `M' = (a + 2E) M`.
//!
//! A comparison `|p| > |q|` of two computed entries is certain when
//! `||p̂| − |q̂|| > 2E + 2u·max(|p̂|, |q̂|)`; `D(±1)` (sums of `n + 1` terms) when
//! `|D̂| > 2(n + 1)u·‖b‖₁` (γ_{n+1} with a factor of 2). Rows are rescaled by
//! powers of two when they grow past 2^±200 (exact, and no comparison changes), so
//! the row products cannot overflow. When any comparison is uncertain, or tight within
//! the marginal tolerance `tol` (as in [`super::jury`]), the answer is `None` and the
//! caller falls back to the winding count ([`super::decide`]).

use super::jury::Verdict;

/// Largest degree handled (stack rows); higher degrees return `None`.
pub const MAX_CHECKED_DEGREE: usize = 63;

const U: f64 = f64::EPSILON / 2.0;
const GAMMA2: f64 = 2.0 * U / (1.0 - 2.0 * U);

/// Certain comparison `p > q` (both ≥ 0) with entry error `e`: Some(true/false), or
/// None when uncertain or within the relative tolerance `tol`.
///
/// The maxima are plain selects, not `f64::max` (whose NaN rule costs a few
/// instructions at every level of every point of a map): a NaN anywhere makes a
/// comparison below false, and the answer None, either way.
#[inline]
fn certain(p: f64, q: f64, e: f64, tol: f64) -> Option<bool> {
    let big = if p > q { p } else { q };
    let floor = if big > f64::MIN_POSITIVE {
        big
    } else {
        f64::MIN_POSITIVE
    };
    let gap = (p - q).abs();
    if gap > 2.0 * e + 2.0 * U * big && gap > tol * floor {
        Some(p > q)
    } else {
        None
    }
}

/// The Jury verdict of `asc` (ascending coefficients, trailing zeros ignored) when
/// every comparison is certain (see module docs): `Some(Stable)` or
/// `Some(Unstable)`; `None` when the table cannot decide in f64.
pub fn jury_verdict_checked(asc: &[f64], tol: f64) -> Option<Verdict> {
    let mut len = asc.len();
    while len > 1 && asc[len - 1] == 0.0 {
        len -= 1;
    }
    if len == 0 {
        return None;
    }
    let n = len - 1;
    if n > MAX_CHECKED_DEGREE {
        return None;
    }
    // A NaN or ±inf coefficient makes the first row's norm non-finite: `core`
    // refuses it there (one pass over the coefficients, not two).
    let asc = &asc[..len];
    dispatch::<false>(asc, n, tol, 1.0)
}

/// [`jury_verdict_checked`] of the scaled polynomial `P(r·z)` (its zeros are those of
/// `P` divided by r, so `Some(Stable)` means every zero of `P` has modulus below r),
/// with no tolerance: only certainty. The rounding of the scaled coefficients
/// (`a_j r^j`, at most `(j + 1)u` relative) enters the error bound of the first row,
/// so the answer holds for the exact `P(r·z)`.
pub fn jury_verdict_checked_scaled(asc: &[f64], r: f64) -> Option<Verdict> {
    let mut len = asc.len();
    while len > 1 && asc[len - 1] == 0.0 {
        len -= 1;
    }
    if len == 0 || !(r.is_finite() && r > 0.0) || asc[..len].iter().any(|c| !c.is_finite()) {
        return None;
    }
    let n = len - 1;
    if n > MAX_CHECKED_DEGREE {
        return None;
    }
    dispatch::<true>(&asc[..len], n, 0.0, r)
}

/// Fixed-size rows per degree, as in [`super::jury_fast`].
#[inline(always)]
fn dispatch<const SCALED: bool>(asc: &[f64], n: usize, tol: f64, r: f64) -> Option<Verdict> {
    match n {
        // A nonzero constant has no zeros (a non-finite one decides nothing).
        0 => asc[0].is_finite().then_some(Verdict::Stable),
        1 => core::<2, SCALED>(asc, n, tol, r),
        2 => core::<3, SCALED>(asc, n, tol, r),
        3 => core::<4, SCALED>(asc, n, tol, r),
        4 => core::<5, SCALED>(asc, n, tol, r),
        5 => core::<6, SCALED>(asc, n, tol, r),
        6 => core::<7, SCALED>(asc, n, tol, r),
        7 => core::<8, SCALED>(asc, n, tol, r),
        8 => core::<9, SCALED>(asc, n, tol, r),
        9..=15 => core::<16, SCALED>(asc, n, tol, r),
        16..=31 => core::<32, SCALED>(asc, n, tol, r),
        _ => core::<{ MAX_CHECKED_DEGREE + 1 }, SCALED>(asc, n, tol, r),
    }
}

/// 2^200 and 2^-200: rows are rescaled outside this range.
const HI: f64 = 1.606_938_044_258_990_3e60;
const LO: f64 = 6.223_015_277_861_142e-61;

#[inline(always)]
fn core<const CAP: usize, const SCALED: bool>(
    asc: &[f64],
    n: usize,
    tol: f64,
    r: f64,
) -> Option<Verdict> {
    let sign = if asc[n] < 0.0 { -1.0 } else { 1.0 };
    let mut row = [0.0f64; CAP];
    let mut rev = [0.0f64; CAP];
    let (mut norm, mut d1, mut dm1, mut big) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut pw = 1.0f64;
    for i in 0..=n {
        let b = if SCALED {
            let b = sign * asc[i] * pw;
            pw *= r;
            b
        } else {
            sign * asc[i]
        };
        row[i] = b;
        rev[n - i] = b;
        norm += b.abs();
        // A select, as in `certain` (a NaN is refused below through `norm`).
        if b.abs() > big {
            big = b.abs();
        }
        d1 += b;
        dm1 += if i % 2 == 0 { b } else { -b };
    }
    if !norm.is_finite() {
        // A NaN or ±inf coefficient (or a sum of finite ones that overflows).
        return None;
    }
    if n % 2 == 1 {
        dm1 = -dm1;
    }
    // Entries of the first row are exact, or (scaled) within 2(n + 2)u·max|b| of
    // the exact scaled coefficients.
    let e0 = if SCALED {
        2.0 * (n as f64 + 2.0) * U * big
    } else {
        0.0
    };
    let e_sum = 2.0 * (n as f64 + 1.0) * U * norm * 2.0 + e0 * (n as f64 + 1.0);
    for d in [d1, dm1] {
        if d.abs() <= e_sum || d.abs() <= tol * norm.max(f64::MIN_POSITIVE) {
            return None;
        }
        if d < 0.0 {
            return Some(Verdict::Unstable);
        }
    }
    let (mut e, mut mm) = (e0, big + e0);
    let mut m = n;
    let mut level = 0;
    loop {
        let (first, last) = if level == 0 {
            (rev[0].abs(), row[0].abs())
        } else {
            (row[0].abs(), rev[0].abs())
        };
        match certain(first, last, e, tol)? {
            true => {}
            false => return Some(Verdict::Unstable),
        }
        if m <= 2 {
            break;
        }
        let (r0, rm) = (row[0], rev[0]);
        let a = r0.abs() + rm.abs();
        let (old, old_rev) = (row, rev);
        for i in 0..CAP {
            row[i] = r0 * old[i] - rm * old_rev[i];
        }
        for i in 0..CAP - 1 {
            rev[i] = r0 * old_rev[i + 1] - rm * old[i + 1];
        }
        let e_next = e * (a + 2.0 * mm) + GAMMA2 * a * (mm + e);
        mm *= a + 2.0 * e;
        e = e_next;
        // Exact power-of-two rescaling keeps the products finite.
        if !(LO..=HI).contains(&mm) {
            if !mm.is_finite() || mm == 0.0 {
                return None;
            }
            let s = 2f64.powi(-(mm.log2().round() as i32));
            for i in 0..CAP {
                row[i] *= s;
                rev[i] *= s;
            }
            mm *= s;
            e *= s;
        }
        m -= 1;
        level += 1;
    }
    Some(Verdict::Stable)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Poly;
    use nalgebra::Complex;

    fn from_real_roots(r: &[f64]) -> Vec<f64> {
        Poly::from_roots(&r.iter().map(|&x| Complex::new(x, 0.0)).collect::<Vec<_>>())
            .coeffs()
            .to_vec()
    }

    #[test]
    fn decides_clear_cases_and_refuses_tight_ones() {
        let t = 1e-9;
        assert_eq!(
            jury_verdict_checked(&from_real_roots(&[0.5, -0.3, 0.9]), t),
            Some(Verdict::Stable)
        );
        assert_eq!(
            jury_verdict_checked(&from_real_roots(&[0.5, 1.2]), t),
            Some(Verdict::Unstable)
        );
        // A root at z = 1: D(1) = 0, undecidable by the table.
        assert_eq!(jury_verdict_checked(&from_real_roots(&[0.5, 1.0]), t), None);
        // Not finite: no answer, at any degree.
        assert_eq!(jury_verdict_checked(&[f64::NAN], t), None);
        assert_eq!(jury_verdict_checked(&[0.5, f64::INFINITY, 1.0], t), None);
        assert_eq!(jury_verdict_checked(&[0.5, f64::NAN, 1.0], t), None);
        assert_eq!(jury_verdict_checked(&[f64::MAX, f64::MAX, 1.0], t), None);
        // Degree above the stack rows.
        assert_eq!(jury_verdict_checked(&from_real_roots(&[0.5; 64]), t), None);
        // Scaled: the root at 1 is outside radius 1 − 1e-9 and inside 1 + 1e-9.
        let p = from_real_roots(&[0.5, 1.0]);
        assert_eq!(
            jury_verdict_checked_scaled(&p, 1.0 - 1e-9),
            Some(Verdict::Unstable)
        );
        assert_eq!(
            jury_verdict_checked_scaled(&p, 1.0 + 1e-9),
            Some(Verdict::Stable)
        );
        assert_eq!(
            jury_verdict_checked_scaled(&p, 0.4),
            Some(Verdict::Unstable)
        );
    }

    /// z^20 − 0.5 (all roots at 0.5^(1/20) ≈ 0.966, stable): the plain f64 table
    /// answers, the checked one must either agree or refuse, never contradict.
    #[test]
    fn never_contradicts_on_a_delay_like_polynomial() {
        for d in [5usize, 10, 20, 40, 60] {
            let mut p = vec![0.0; d + 1];
            p[0] = -0.5;
            p[d] = 1.0;
            let v = jury_verdict_checked(&p, 1e-9);
            assert!(v.is_none() || v == Some(Verdict::Stable), "d={d}: {v:?}");
            p[0] = -1.5;
            let v = jury_verdict_checked(&p, 1e-9);
            assert!(v.is_none() || v == Some(Verdict::Unstable), "d={d}: {v:?}");
        }
    }
}
