//! The §3.5 benchmark: two first-order devices `HD_i(s) = K/(m_i s + b_i)`
//! discretized backward-rectangular (3-15), (3-19), and the thesis's closed forms for
//! the entries of (3-14), printed and corrected. These closed forms are an
//! independent check of [`super::immittance`] (tested below).
//!
//! Findings (each tested):
//! * (3-17), (3-18) are right. (3-35), (3-36) ("simplify (3-17)") are not: the
//!   denominator `(1 − cos ω)(2m² + 2mbT + b²T²)` should be
//!   `(1 − cos ω)(2m² + 2mbT) + b²T²`. The sign conclusion drawn from them
//!   (`Re HD ≥ 0 ⟺ m + bT ≥ m cos ω`) is unaffected: the true denominator
//!   `|(m + bT) e^{jω} − m|²` is positive.
//! * (3-28), (3-31), (3-44) print `Im VC = +(Ke T/2) sin ω/(1 − cos ω)`; the complex
//!   (3-26) gives `−(Ke T/2) sin ω/(1 − cos ω)` (a spring's impedance lags). The
//!   thesis's own (3-38)..(3-41) use the correct sign: they match our entries only
//!   with it.
//! * (3-38)..(3-41) are right with two coefficient typos: `a22` lacks the `T²` on its
//!   middle bracket, and `a23` is garbled (`T²(…)T²` and a stray `2T b1 b2 m2`). The
//!   readings are `a12`, `a13` with indices 1 ↔ 2 swapped on the coupling:
//!   `a22 = Ke2 b1b2 T³ + (be2 b1b2 + Ke2 b1m2 + Ke2 b2m1) T² + 2be2(b1m2 + b2m1) T +
//!   2be2 m1m2` and
//!   `a23 = Ke2 b1b2 T³ + (Ke2 b1m2 + Ke2 b2m1 + be2 b1b2) T² +
//!   2(Ke2 m1m2 + be2 b1m2 + be2 b2m1) T + 4 be2 m1m2`.
//! * (3-37) is the passivity condition (3-10) written out, not (3-13).

use super::immittance::{TwoPort, TwoPortOptions};
use super::PassivityError;
use crate::lti::Tf;
use crate::netloop::Coupling;
use nalgebra::Complex;
use serde::{Deserialize, Serialize};

/// Parameters of the benchmark: one gain K for both devices, masses (kg),
/// dampings (N·s/m), period (s), and one coupling per user.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Benchmark {
    /// Device gain K (dimensionless; the TF is `K/(m s + b)` in (m/s)/N).
    pub k: f64,
    /// Device 1 mass, kg.
    pub m1_kg: f64,
    /// Device 1 damping, N·s/m.
    pub b1_n_s_per_m: f64,
    /// Device 2 mass, kg.
    pub m2_kg: f64,
    /// Device 2 damping, N·s/m.
    pub b2_n_s_per_m: f64,
    /// Sample period T, s.
    pub period_s: f64,
    /// Coupling of user 1 (in g12).
    pub c1: Coupling,
    /// Coupling of user 2 (in g21).
    pub c2: Coupling,
}

impl Benchmark {
    /// The two-port (3-14) of the benchmark (backward rectangular, hold (3-23), d = 1).
    pub fn two_port(&self) -> Result<TwoPort, PassivityError> {
        let dev = |m: f64, b: f64| Tf::s(&[self.k], &[m, b]);
        TwoPort::new(
            &dev(self.m1_kg, self.b1_n_s_per_m),
            &dev(self.m2_kg, self.b2_n_s_per_m),
            TwoPortOptions::with_period(self.period_s),
        )
    }
}

/// (3-17): `Re HD = TK(m cos ω − m − bT)/(2m² cos ω + 2mbT cos ω − 2m² − 2mbT − b²T²)`.
pub fn re_hd_3_17(k: f64, m: f64, b: f64, t: f64, omega: f64) -> f64 {
    let c = omega.cos();
    t * k * (m * c - m - b * t)
        / (2.0 * m * m * c + 2.0 * m * b * t * c - 2.0 * m * m - 2.0 * m * b * t - b * b * t * t)
}

/// (3-18): `Im HD = TKm sin ω/(same denominator as (3-17))`.
pub fn im_hd_3_18(k: f64, m: f64, b: f64, t: f64, omega: f64) -> f64 {
    let c = omega.cos();
    t * k * m * omega.sin()
        / (2.0 * m * m * c + 2.0 * m * b * t * c - 2.0 * m * m - 2.0 * m * b * t - b * b * t * t)
}

/// (3-35) as printed: `TK(m + bT − m cos ω)/((1 − cos ω)(2m² + 2mbT + b²T²))` (wrong).
pub fn re_hd_3_35_as_printed(k: f64, m: f64, b: f64, t: f64, omega: f64) -> f64 {
    let c = omega.cos();
    t * k * (m + b * t - m * c) / ((1.0 - c) * (2.0 * m * m + 2.0 * m * b * t + b * b * t * t))
}

/// (3-35) corrected: `TK(m + bT − m cos ω)/((1 − cos ω)(2m² + 2mbT) + b²T²)`.
pub fn re_hd_3_35_corrected(k: f64, m: f64, b: f64, t: f64, omega: f64) -> f64 {
    let c = omega.cos();
    t * k * (m + b * t - m * c) / ((1.0 - c) * (2.0 * m * m + 2.0 * m * b * t) + b * b * t * t)
}

/// (3-27), (3-28) as printed: `be + Ke T/2 + j (Ke T/2) sin ω/(1 − cos ω)` (N·s/m);
/// the imaginary sign is a typo, see the module docs.
pub fn vc_3_27_3_28_as_printed(c: Coupling, t: f64, omega: f64) -> Complex<f64> {
    Complex::new(
        c.be + 0.5 * c.ke * t,
        0.5 * c.ke * t * omega.sin() / (1.0 - omega.cos()),
    )
}

/// The coefficients `a_ij`, `d_ij` below (3-41).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct Coefficients {
    pub a11: f64,
    pub a12: f64,
    pub a13: f64,
    pub a14: f64,
    pub a21: f64,
    pub a22: f64,
    pub a23: f64,
    pub a24: f64,
    pub d11: f64,
    pub d12: f64,
    pub d21: f64,
    pub d22: f64,
}

/// The coefficients as printed (`printed = true`, with the `a22`, `a23` typos) or
/// corrected.
pub fn coefficients(p: &Benchmark, printed: bool) -> Coefficients {
    let (m1, b1, m2, b2, t) = (p.m1_kg, p.b1_n_s_per_m, p.m2_kg, p.b2_n_s_per_m, p.period_s);
    let (ke1, be1, ke2, be2) = (p.c1.ke, p.c1.be, p.c2.ke, p.c2.be);
    let t2 = t * t;
    let t3 = t2 * t;
    let a22_bracket = be2 * b1 * b2 + ke2 * b1 * m2 + ke2 * b2 * m1;
    Coefficients {
        a11: 2.0 * be1 * b1 * b2 * t2 + 2.0 * be1 * (b2 * m1 + b1 * m2) * t + 2.0 * be1 * m1 * m2,
        a12: ke1 * b1 * b2 * t3
            + (be1 * b1 * b2 + ke1 * b1 * m2 + ke1 * b2 * m1) * t2
            + 2.0 * be1 * (b2 * m1 + b1 * m2) * t
            + 2.0 * be1 * m1 * m2,
        a13: ke1 * b1 * b2 * t3
            + (ke1 * b1 * m2 + ke1 * b2 * m1 + be1 * b1 * b2) * t2
            + 2.0 * (ke1 * m1 * m2 + be1 * b1 * m2 + be1 * b2 * m1) * t
            + 4.0 * be1 * m1 * m2,
        a14: (ke1 * b1 * m2 + ke1 * b2 * m1 - be1 * b1 * b2) * t2
            + 2.0 * ke1 * m1 * m2 * t
            + 2.0 * be1 * m1 * m2,
        a21: 2.0 * be2 * b1 * b2 * t2 + 2.0 * be2 * (b1 * m2 + b2 * m1) * t + 2.0 * be2 * m1 * m2,
        a22: ke2 * b1 * b2 * t3
            + a22_bracket * if printed { 1.0 } else { t2 }
            + 2.0 * be2 * (b1 * m2 + b2 * m1) * t
            + 2.0 * be2 * m1 * m2,
        a23: if printed {
            ke2 * b1 * b2 * t3
                + t2 * (ke2 * b1 * m2 + ke2 * b2 * m1 + be2 * b1 * b2) * t2
                + 2.0 * t * b1 * b2 * m2
                + 2.0 * m1 * (ke2 * m2 + b2 * be2) * t
                + 4.0 * be2 * m1 * m2
        } else {
            ke2 * b1 * b2 * t3
                + (ke2 * b1 * m2 + ke2 * b2 * m1 + be2 * b1 * b2) * t2
                + 2.0 * (ke2 * m1 * m2 + be2 * b1 * m2 + be2 * b2 * m1) * t
                + 4.0 * be2 * m1 * m2
        },
        a24: (ke2 * b1 * m2 + ke2 * b2 * m1 - be2 * b1 * b2) * t2
            + 2.0 * t * ke2 * m1 * m2
            + 2.0 * be2 * m1 * m2,
        d11: 2.0 * b1 * m1 * t + 2.0 * m1 * m1,
        d12: b1 * b1 * t2 + 2.0 * b1 * m1 * t + 2.0 * m1 * m1,
        d21: 2.0 * m2 * b2 * t + 2.0 * m2 * m2,
        d22: b2 * b2 * t2 + 2.0 * b2 * m2 * t + 2.0 * m2 * m2,
    }
}

/// `(g12, g21)` from (3-38)..(3-41) with coefficients `k`, at `ω` (rad/sample,
/// not a multiple of 2π).
pub fn off_diagonal_3_38_to_3_41(
    p: &Benchmark,
    k: &Coefficients,
    omega: f64,
) -> (Complex<f64>, Complex<f64>) {
    let (c, s) = (omega.cos(), omega.sin());
    let tk2 = p.period_s * p.period_s * p.k * p.k;
    let den = (k.d11 * c - k.d12) * (k.d21 * c - k.d22);
    let re12 = -0.5 * (1.0 + c) * (k.a11 * c - k.a12) * tk2 / den;
    let re21 = -0.5 * (1.0 + c) * (k.a21 * c - k.a22) * tk2 / den;
    let im12 = 0.5 * tk2 * (k.a11 * c * c - k.a13 * c + k.a14) * s / (den * (c - 1.0));
    let im21 = 0.5 * tk2 * (k.a21 * c * c - k.a23 * c + k.a24) * s / (den * (c - 1.0));
    (Complex::new(re12, im12), Complex::new(re21, im21))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passivity::immittance::coupling_impedance;

    fn bench() -> Benchmark {
        Benchmark {
            k: 1.7,
            m1_kg: 0.7,
            b1_n_s_per_m: 2.0,
            m2_kg: 1.3,
            b2_n_s_per_m: 0.5,
            period_s: 0.01,
            c1: Coupling { ke: 50.0, be: 3.0 },
            c2: Coupling { ke: 80.0, be: 1.5 },
        }
    }

    const W: [f64; 5] = [0.3, 1.0, 2.0, 2.9, 4.0];

    #[test]
    fn re_and_im_of_hd_match_3_17_and_3_18_not_3_35() {
        let p = bench();
        let tp = p.two_port().unwrap();
        for w in W {
            let h = tp.hd1().value(w).unwrap();
            let (re, im) = (
                re_hd_3_17(p.k, p.m1_kg, p.b1_n_s_per_m, p.period_s, w),
                im_hd_3_18(p.k, p.m1_kg, p.b1_n_s_per_m, p.period_s, w),
            );
            assert!((h.re - re).abs() < 1e-12 * re.abs(), "{w}");
            assert!((h.im - im).abs() < 1e-12 * im.abs().max(1e-12), "{w}");
            let fixed = re_hd_3_35_corrected(p.k, p.m1_kg, p.b1_n_s_per_m, p.period_s, w);
            assert!((h.re - fixed).abs() < 1e-12 * re.abs());
            let printed = re_hd_3_35_as_printed(p.k, p.m1_kg, p.b1_n_s_per_m, p.period_s, w);
            // The typo is the b²T² term: small at T = 0.01 s, but far above round-off.
            assert!(
                (printed - re).abs() > 1e-5 * re.abs(),
                "{w}: (3-35) should differ"
            );
            assert!(h.re > 0.0);
        }
    }

    #[test]
    fn off_diagonal_match_3_38_to_3_41_with_corrected_a22_a23() {
        let p = bench();
        let tp = p.two_port().unwrap();
        let fixed = coefficients(&p, false);
        let printed = coefficients(&p, true);
        for w in W {
            let m = tp.matrix(w, p.c1, p.c2).unwrap();
            let (g12, g21) = off_diagonal_3_38_to_3_41(&p, &fixed, w);
            assert!(
                (m.g12 - g12).norm() < 1e-10 * g12.norm(),
                "{w}: {} {}",
                m.g12,
                g12
            );
            assert!(
                (m.g21 - g21).norm() < 1e-10 * g21.norm(),
                "{w}: {} {}",
                m.g21,
                g21
            );
            let (p12, p21) = off_diagonal_3_38_to_3_41(&p, &printed, w);
            assert!(
                (m.g12 - p12).norm() < 1e-10 * g12.norm(),
                "a1j are printed right"
            );
            assert!(
                (m.g21 - p21).norm() > 1e-3 * g21.norm(),
                "{w}: printed a22/a23 differ"
            );
        }
    }

    #[test]
    fn printed_im_vc_has_the_wrong_sign() {
        let p = bench();
        for w in W {
            let ours = coupling_impedance(w, p.c1, p.period_s).unwrap();
            let printed = vc_3_27_3_28_as_printed(p.c1, p.period_s, w);
            assert!((ours.re - printed.re).abs() < 1e-12);
            assert!((ours.im + printed.im).abs() < 1e-9 * printed.im.abs());
        }
        // With the printed sign, (3-38)'s Re g12 is not reproduced.
        let tp = p.two_port().unwrap();
        let s = tp.sample(1.0).unwrap();
        let wrong = s.a * vc_3_27_3_28_as_printed(p.c1, p.period_s, 1.0);
        let (g12, _) = off_diagonal_3_38_to_3_41(&p, &coefficients(&p, false), 1.0);
        assert!((wrong.re - g12.re).abs() > 1e-3 * g12.re.abs());
    }
}
