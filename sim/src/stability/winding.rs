//! A certified count of the zeros of a real polynomial inside the circle `|z| = r`
//! (the argument principle), valid at any degree the project allows.
//!
//! **Method.** The number of zeros inside `|z| < r` is the winding number of
//! `P(r e^{iθ})` about 0 as θ runs over `[0, 2π)`. The circle is cut into arcs,
//! adaptively, so that on each arc (centre `c`, angular half-width `h`, so every
//! point `z` of it has `|z − c| ≤ δ = r h`) the whole image lies in a disk that
//! excludes 0:
//!
//! `|P(z) − v| ≤ e₀ + (|v′| + e₁) δ + (|v″|/2 + e₂) δ² + M₃ δ³/6 ≤ 0.9 |v|`,
//!
//! where `v`, `v′`, `v″` are the computed `P(c)`, `P′(c)`, `P″(c)` (Horner in f64),
//! `e₀`, `e₁`, `e₂` their a-priori rounding-error bounds, and
//! `M₃ = Σ j(j−1)(j−2)|a_j| r^{j−3}` bounds `|P‴|` on the disk `|w| ≤ r`, which holds
//! every chord of the arc (Taylor with remainder). Then
//! the argument of `P` stays within asin(0.9) ≈ 1.12 rad of `arg v` over each arc, so
//! the argument change between the centres of neighbouring arcs (which share a
//! boundary point) is less than 2.24 rad < π and equals the principal value of
//! `arg(v_{k+1}/v_k)`. The sum of these, over
//! 2π, is the winding number exactly.
//!
//! **Rounding bounds.** For Horner's rule on complex `z` with `|z| ≤ r`,
//! `|fl(P(z)) − P(z)| ≤ γ · Σ|a_j| r^j` with `γ ≈ 4 n u` (Higham, *Accuracy and
//! Stability of Numerical Algorithms*, §5.1, complex arithmetic); we use `16 (n + 1) u`
//! (a safety factor of 4), the same for `P′` with `Σ j|a_j| r^{j−1}`, and add the error
//! of the evaluation point itself (`|fl(r e^{iθ}) − r e^{iθ}| ≤ 8 u r`) through the
//! next derivative bound. The absolute sums are inflated by `1 + 8(n + 2)u` to bound
//! their own rounding. Coefficients are taken as exact: the answer is about the f64
//! polynomial given.
//!
//! **When it cannot decide.** A zero on the circle (or within about `1e-14` of it,
//! where the rounding bound exceeds `|P|`) makes the arcs shrink without end; below a
//! half-width of `1e-11` rad, or after `max_evals` evaluations, the count is refused
//! with a [`CountError`], never guessed.

use nalgebra::Complex;
use std::f64::consts::PI;

/// Unit roundoff of f64.
const U: f64 = f64::EPSILON / 2.0;

/// Smallest arc half-width, rad, before the count is refused (a zero is on the circle
/// within the rounding bound).
const MIN_HALF_WIDTH: f64 = 1e-11;

/// The image of each arc lies in a disk of radius at most `ACCEPT·|v|` about the
/// computed centre value `v`: its argument varies by at most asin(0.9) ≈ 1.12 rad, so
/// two neighbouring arcs together by less than π (2.24 rad).
const ACCEPT: f64 = 0.9;

/// Slack added to every arc's half-width, rad, so that arcs computed with rounded
/// angles still overlap and cover the circle.
const COVER_SLACK: f64 = 1e-12;

/// Why a count could not be certified.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CountError {
    /// A zero lies on the circle or within the rounding bound of it.
    #[error("a zero lies on the circle |z| = {0} or within rounding error of it")]
    NearCircle(f64),
    /// The evaluation budget ran out before the circle was covered.
    #[error("the evaluation budget of {0} points ran out")]
    Budget(usize),
    /// A coefficient or the radius is not finite, the radius is not positive, or the
    /// polynomial is zero.
    #[error("not a finite non-zero polynomial and positive radius")]
    BadInput,
}

/// A certified count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Count {
    /// Zeros strictly inside `|z| < r`, with multiplicity.
    pub inside: usize,
    /// The degree of the polynomial (trailing zero coefficients ignored).
    pub degree: usize,
    /// Points evaluated (each costs two Horner passes of `degree` steps).
    pub evaluations: usize,
}

/// The default evaluation budget for a polynomial of degree `n`.
pub fn default_budget(n: usize) -> usize {
    200 * (n + 1) + 20_000
}

/// `P(z)`, `P′(z)` and `P″(z)/2` by Horner's rule on ascending coefficients.
#[inline]
fn horner3(asc: &[f64], z: Complex<f64>) -> (Complex<f64>, Complex<f64>, Complex<f64>) {
    let n = asc.len() - 1;
    let mut p = Complex::new(asc[n], 0.0);
    let mut dp = Complex::new(0.0, 0.0);
    let mut hp = Complex::new(0.0, 0.0);
    for &a in asc[..n].iter().rev() {
        hp = hp * z + dp;
        dp = dp * z + p;
        p = p * z + a;
    }
    (p, dp, hp)
}

/// Counts the zeros of the polynomial with ascending coefficients `asc` strictly
/// inside `|z| < r`, certified (see module docs), with at most `max_evals` points.
pub fn zeros_inside(asc: &[f64], r: f64, max_evals: usize) -> Result<Count, CountError> {
    let mut len = asc.len();
    while len > 1 && asc[len - 1] == 0.0 {
        len -= 1;
    }
    if len == 0 || !(r.is_finite() && r > 0.0) || asc[..len].iter().any(|c| !c.is_finite()) {
        return Err(CountError::BadInput);
    }
    let asc = &asc[..len];
    let n = len - 1;
    if n == 0 {
        return if asc[0] == 0.0 {
            Err(CountError::BadInput)
        } else {
            Ok(Count {
                inside: 0,
                degree: 0,
                evaluations: 0,
            })
        };
    }
    // Absolute sums at a radius slightly above r (the computed points may lie a few
    // ulps outside the circle), inflated for their own rounding.
    let rh = r * (1.0 + 8.0 * U);
    // m_k = Σ j(j−1)…(j−k+1) |a_j| rh^(j−k) bounds |P^(k)| on |w| ≤ rh.
    let (mut m0, mut m1, mut m2, mut m3) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut pw = [1.0f64, 0.0, 0.0, 0.0]; // rh^j, rh^(j-1), rh^(j-2), rh^(j-3)
    for (j, &a) in asc.iter().enumerate() {
        let a = a.abs();
        let jf = j as f64;
        m0 += a * pw[0];
        m1 += jf * a * pw[1];
        m2 += jf * (jf - 1.0) * a * pw[2];
        m3 += jf * (jf - 1.0) * (jf - 2.0) * a * pw[3];
        pw = [pw[0] * rh, pw[0], pw[1], pw[2]];
    }
    let inflate = 1.0 + 8.0 * (n as f64 + 2.0) * U;
    let (m0, m1, m2, m3) = (m0 * inflate, m1 * inflate, m2 * inflate, m3 * inflate);
    if !(m0.is_finite() && m1.is_finite() && m2.is_finite() && m3.is_finite()) {
        return Err(CountError::BadInput);
    }
    let g = 16.0 * (n as f64 + 1.0) * U;
    let point_err = 8.0 * U * r;
    let e0 = g * m0 + m1 * point_err;
    let e1 = g * m1 + m2 * point_err;
    // Error of the computed P″/2.
    let e2 = 0.5 * (g * m2 + m3 * point_err);

    let two_pi = 2.0 * PI;
    let mut theta = 0.0f64;
    let mut h = (PI / (4.0 * (n as f64 + 1.0))).min(PI / 8.0);
    let mut first: Option<Complex<f64>> = None;
    let mut prev = Complex::new(0.0, 0.0);
    let mut total = 0.0f64;
    let mut evals = 0usize;
    while two_pi - theta > COVER_SLACK {
        let hh = h.min((two_pi - theta) / 2.0);
        if hh < MIN_HALF_WIDTH {
            return Err(CountError::NearCircle(r));
        }
        if evals >= max_evals {
            return Err(CountError::Budget(max_evals));
        }
        evals += 1;
        let c = theta + hh;
        let z = Complex::new(r * c.cos(), r * c.sin());
        let (v, dv, hv) = horner3(asc, z);
        let delta = r * (hh + COVER_SLACK);
        // Taylor at c to second order, remainder through max |P‴| ≤ m3.
        let bound = e0
            + (dv.norm() + e1) * delta
            + (hv.norm() + e2) * delta * delta
            + m3 * delta * delta * delta / 6.0;
        if bound <= ACCEPT * v.norm() {
            match first {
                None => first = Some(v),
                Some(_) => total += (v * prev.conj()).arg(),
            }
            prev = v;
            theta = c + hh;
            // Next half-width from the first-order term at this point (a guess, not
            // part of the proof: the test above is), between hh/2 and 2hh.
            let guess = 0.6 * ACCEPT * v.norm() / (r * (dv.norm() + e1) + f64::MIN_POSITIVE);
            h = guess.clamp(hh / 2.0, 2.0 * hh).min(PI / 8.0);
        } else {
            h = hh / 2.0;
        }
    }
    let f = first.ok_or(CountError::NearCircle(r))?;
    total += (f * prev.conj()).arg();
    let w = total / two_pi;
    let k = w.round();
    // Each term is exact to a few ulps of π; a sum far from an integer would be a
    // bug in the bounds, reported rather than rounded away.
    if (w - k).abs() > 0.25 || k < 0.0 || k > n as f64 {
        return Err(CountError::NearCircle(r));
    }
    Ok(Count {
        inside: k as usize,
        degree: n,
        evaluations: evals,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Poly;
    use proptest::prelude::*;

    fn from_roots(r: &[Complex<f64>]) -> Vec<f64> {
        Poly::from_roots(r).coeffs().to_vec()
    }

    #[test]
    fn counts_known_roots() {
        // Roots 0.5, −0.9, 1.2 and the pair 1.05 e^{±0.3i}.
        let r = [
            Complex::new(0.5, 0.0),
            Complex::new(-0.9, 0.0),
            Complex::new(1.2, 0.0),
            Complex::from_polar(1.05, 0.3),
            Complex::from_polar(1.05, -0.3),
        ];
        let p = from_roots(&r);
        let at = |rad| zeros_inside(&p, rad, 100_000).unwrap().inside;
        assert_eq!(at(0.4), 0);
        assert_eq!(at(0.6), 1);
        assert_eq!(at(1.0), 2);
        assert_eq!(at(1.1), 4);
        assert_eq!(at(2.0), 5);
    }

    #[test]
    fn refuses_a_zero_on_the_circle() {
        let p = from_roots(&[Complex::new(1.0, 0.0), Complex::new(0.3, 0.0)]);
        assert_eq!(
            zeros_inside(&p, 1.0, 100_000),
            Err(CountError::NearCircle(1.0))
        );
        assert_eq!(zeros_inside(&p, 1.0 + 1e-9, 100_000).unwrap().inside, 2);
        assert_eq!(zeros_inside(&p, 1.0 - 1e-9, 100_000).unwrap().inside, 1);
        assert_eq!(
            zeros_inside(&[f64::NAN, 1.0], 1.0, 10),
            Err(CountError::BadInput)
        );
        assert_eq!(
            zeros_inside(&[0.0, 0.0], 1.0, 10),
            Err(CountError::BadInput)
        );
    }

    /// z^1000 − 0.5: every zero has modulus 0.5^(1/1000) ≈ 0.99931 (a degree the f64
    /// Jury table cannot handle).
    #[test]
    fn high_degree() {
        let mut p = vec![0.0; 1001];
        p[0] = -0.5;
        p[1000] = 1.0;
        let rho = 0.5f64.powf(1e-3);
        assert_eq!(zeros_inside(&p, rho - 1e-6, 10_000_000).unwrap().inside, 0);
        assert_eq!(
            zeros_inside(&p, rho + 1e-6, 10_000_000).unwrap().inside,
            1000
        );
        assert_eq!(zeros_inside(&p, 1.0, 10_000_000).unwrap().inside, 1000);
    }

    proptest! {
        /// The count equals the number of prescribed roots inside, away from the
        /// circle.
        #[test]
        fn matches_prescribed_roots(mods in proptest::collection::vec(0.1f64..1.9, 1..12),
                                    args in proptest::collection::vec(0.0f64..3.1, 12),
                                    r in 0.5f64..1.5) {
            let mut roots = Vec::new();
            let mut inside = 0;
            for (i, &m) in mods.iter().enumerate() {
                prop_assume!((m - r).abs() > 1e-3);
                let a = args[i];
                if i % 2 == 0 {
                    roots.push(Complex::new(m, 0.0));
                    inside += usize::from(m < r);
                } else {
                    roots.push(Complex::from_polar(m, a));
                    roots.push(Complex::from_polar(m, -a));
                    inside += 2 * usize::from(m < r);
                }
            }
            let p = from_roots(&roots);
            let c = zeros_inside(&p, r, 1_000_000).unwrap();
            prop_assert_eq!(c.inside, inside);
        }
    }
}
