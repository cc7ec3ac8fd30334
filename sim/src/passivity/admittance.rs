//! A device velocity/force transfer function `HD(s)` ((m/s)/N) discretized and
//! evaluated on the unit circle `z = e^{jω}` (ω in rad/sample).
//!
//! Every value is kept as `(z − 1)^k · rest(z)` ([`ZFactored`]). The PHANToM TFs
//! (2-98), (2-100), (2-102) have a zero at `s = 0`, which every discretization used
//! here maps to a zero at `z = 1`; the coupling (3-42) has a pole there. Keeping the
//! power of `(z − 1)` as an integer lets the immittance matrix cancel the two exactly,
//! so `g12` is finite (zero) at `ω = 0` instead of `0·∞`, and the criteria stay
//! accurate at `ω = 1e-6` rad/sample, where every term is `O(ω²)` or smaller.
//! `z − 1` itself is computed as `−2 sin²(ω/2) + j sin ω`, without cancellation.
//!
//! Discretizations ([`HdDiscretization`]):
//! * backward rectangular `s → (z − 1)/(T z)`, as the thesis did (3-15), (3-19) and
//!   §3.6 item (1) ("the procedure has been shown in the last section");
//! * exact zero-order hold (step invariant), for comparison;
//! * Tustin `s → (2/T)(z − 1)/(z + 1)`, for comparison.
//!
//! For the two substitution rules, with `s = a(z)/c(z)` and
//! `HD(s) = s^k · Np(s)/Dp(s)` (`Np(0) ≠ 0`, `Dp(0) ≠ 0`; `k` may be negative),
//! `HD(z) = a^k · c^r · Hom(Np)/Hom(Dp)` where `r = deg D − deg N` is the relative
//! degree and `Hom(p) = Σ p_i a^i c^{deg p − i}`. For backward rectangular
//! `a = z − 1`, `c = T z`; for Tustin `a = (2/T)(z − 1)`, `c = z + 1`. No division by
//! `c` occurs, so Tustin's `z = −1` is not a special case.

use super::PassivityError;
use crate::lti::{c2d_backward, c2d_tustin, c2d_zoh_factored, Domain, Poly, Tf};
use nalgebra::Complex;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How the continuous device TF is mapped to `z`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum HdDiscretization {
    /// Backward rectangular `s → (z − 1)/(T z)` (3-15): the thesis's choice.
    #[default]
    BackwardRectangular,
    /// Exact zero-order-hold (step-invariant) discretization.
    Zoh,
    /// Tustin (bilinear) `s → (2/T)(z − 1)/(z + 1)`.
    Tustin,
}

/// A value `(z − 1)^zm1_power · rest` at one point of the unit circle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZFactored {
    /// Power of `(z − 1)`; negative for poles at `z = 1`.
    pub zm1_power: i32,
    /// The remaining factor, finite and evaluated at the point.
    pub rest: Complex<f64>,
}

impl ZFactored {
    /// A value with no `(z − 1)` factor.
    pub fn constant(c: Complex<f64>) -> Self {
        ZFactored {
            zm1_power: 0,
            rest: c,
        }
    }

    /// The value at `ω` (rad/sample), the same `ω` the factor was evaluated at.
    /// At `z = 1` a positive power gives 0 and a negative one is an error.
    pub fn value(self, omega_rad_per_sample: f64) -> Result<Complex<f64>, PassivityError> {
        let singular = PassivityError::Singular {
            omega_rad_per_sample,
        };
        if !(self.rest.re.is_finite() && self.rest.im.is_finite()) {
            return Err(singular);
        }
        let zm1 = z_minus_1(omega_rad_per_sample);
        if zm1.re == 0.0 && zm1.im == 0.0 {
            return match self.zm1_power {
                k if k > 0 => Ok(Complex::new(0.0, 0.0)),
                0 => Ok(self.rest),
                _ => Err(singular),
            };
        }
        let v = zm1.powi(self.zm1_power) * self.rest;
        if v.re.is_finite() && v.im.is_finite() {
            Ok(v)
        } else {
            Err(singular)
        }
    }
}

impl std::ops::Mul for ZFactored {
    type Output = ZFactored;

    /// The product: powers of `(z − 1)` add, the rests multiply.
    fn mul(self, other: ZFactored) -> ZFactored {
        ZFactored {
            zm1_power: self.zm1_power + other.zm1_power,
            rest: self.rest * other.rest,
        }
    }
}

/// `ω` reduced to `(−π, π]` (rad/sample). Every quantity here is `2π`-periodic, and
/// the reduction makes `ω = 2π` land exactly on `z = 1`.
pub fn reduce_omega(omega_rad_per_sample: f64) -> f64 {
    let two_pi = 2.0 * PI;
    let r = omega_rad_per_sample - two_pi * (omega_rad_per_sample / two_pi).round();
    if r <= -PI {
        r + two_pi
    } else {
        r
    }
}

/// `z = e^{jω}` for `ω` in rad/sample.
pub fn z_at(omega_rad_per_sample: f64) -> Complex<f64> {
    let w = reduce_omega(omega_rad_per_sample);
    Complex::new(w.cos(), w.sin())
}

/// `z − 1 = e^{jω} − 1 = −2 sin²(ω/2) + j sin ω`, accurate for small `ω`.
pub fn z_minus_1(omega_rad_per_sample: f64) -> Complex<f64> {
    let w = reduce_omega(omega_rad_per_sample);
    let h = (0.5 * w).sin();
    Complex::new(-2.0 * h * h, w.sin())
}

/// Number of exact zero coefficients at the low end (the power of the `x` factor).
fn low_zeros(p: &Poly) -> usize {
    p.coeffs().iter().take_while(|&&c| c == 0.0).count()
}

/// `Σ p_i a^i c^{deg − i}` (Horner in `a`, weights in `c`).
fn homogeneous(p: &[f64], a: Complex<f64>, c: Complex<f64>) -> Complex<f64> {
    let d = p.len() - 1;
    let mut acc = Complex::new(p[d], 0.0);
    let mut cpow = Complex::new(1.0, 0.0);
    for i in (0..d).rev() {
        cpow *= c;
        acc = acc * a + cpow * p[i];
    }
    acc
}

#[derive(Debug, Clone, PartialEq)]
enum Form {
    /// `a^k c^r Hom(np)/Hom(dp)`, `a = sigma·(z − 1)`.
    Substitution {
        k: i32,
        reldeg: usize,
        np: Vec<f64>,
        dp: Vec<f64>,
        sigma: f64,
        tustin: bool,
    },
    /// `(z − 1)^k num(z)/den(z)` from the exact ZOH.
    Zoh { k: i32, num: Poly, den: Poly },
}

/// A discretized device admittance `HD(z)` ((m/s)/N), evaluated exactly at `e^{jω}`.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteAdmittance {
    continuous: Tf,
    method: HdDiscretization,
    period_s: f64,
    form: Form,
}

fn check_period(period_s: f64) -> Result<(), PassivityError> {
    if period_s.is_finite() && period_s > 0.0 {
        Ok(())
    } else {
        Err(PassivityError::BadPeriod(period_s))
    }
}

impl DiscreteAdmittance {
    /// Discretizes the continuous velocity/force TF `hd` ((m/s)/N, in `s`) with
    /// period `period_s` (s). The TF must be proper with finite coefficients and a
    /// non-zero denominator; the exact ZOH additionally needs it strictly proper.
    pub fn new(hd: &Tf, method: HdDiscretization, period_s: f64) -> Result<Self, PassivityError> {
        check_period(period_s)?;
        if hd.domain != Domain::S {
            return Err(PassivityError::BadPlant(
                "the device TF must be continuous (in s)".into(),
            ));
        }
        let finite = |p: &Poly| p.coeffs().iter().all(|c| c.is_finite());
        if !finite(&hd.num) || !finite(&hd.den) {
            return Err(PassivityError::BadPlant("non-finite coefficient".into()));
        }
        if hd.den.is_zero() {
            return Err(PassivityError::BadPlant("zero denominator".into()));
        }
        if !hd.is_proper() {
            return Err(PassivityError::BadPlant(
                "the device TF must be proper (deg num ≤ deg den)".into(),
            ));
        }
        let form = match method {
            HdDiscretization::BackwardRectangular | HdDiscretization::Tustin => {
                let tustin = method == HdDiscretization::Tustin;
                if hd.num.is_zero() {
                    Form::Substitution {
                        k: 0,
                        reldeg: 0,
                        np: vec![0.0],
                        dp: vec![1.0],
                        sigma: 1.0,
                        tustin,
                    }
                } else {
                    let m = low_zeros(&hd.num);
                    let q = low_zeros(&hd.den);
                    let np = hd.num.coeffs()[m..].to_vec();
                    let dp = hd.den.coeffs()[q..].to_vec();
                    Form::Substitution {
                        k: m as i32 - q as i32,
                        reldeg: hd.den.degree() - hd.num.degree(),
                        np,
                        dp,
                        sigma: if tustin { 2.0 / period_s } else { 1.0 },
                        tustin,
                    }
                }
            }
            HdDiscretization::Zoh => {
                let f = c2d_zoh_factored(hd, period_s).ok_or_else(|| {
                    PassivityError::BadPlant(
                        "exact ZOH needs a strictly proper TF with a state-space realization"
                            .into(),
                    )
                })?;
                Form::Zoh {
                    k: f.z_minus_1 as i32,
                    num: f.num,
                    den: f.den,
                }
            }
        };
        Ok(DiscreteAdmittance {
            continuous: hd.clone(),
            method,
            period_s,
            form,
        })
    }

    /// The continuous TF this was built from.
    pub fn continuous(&self) -> &Tf {
        &self.continuous
    }

    /// The discretization used.
    pub fn method(&self) -> HdDiscretization {
        self.method
    }

    /// Sample period T in s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// Power of `(z − 1)` in `HD(z)`: 1 for the PHANToM TFs (zero at `s = 0`).
    pub fn zm1_power(&self) -> i32 {
        match &self.form {
            Form::Substitution { k, .. } | Form::Zoh { k, .. } => *k,
        }
    }

    /// `HD(e^{jω})` in factored form, `ω` in rad/sample.
    pub fn eval(&self, omega_rad_per_sample: f64) -> ZFactored {
        let z = z_at(omega_rad_per_sample);
        match &self.form {
            Form::Substitution {
                k,
                reldeg,
                np,
                dp,
                sigma,
                tustin,
            } => {
                let zm1 = z_minus_1(omega_rad_per_sample);
                let (a, c) = if *tustin {
                    (zm1 * *sigma, z + 1.0)
                } else {
                    (zm1, z * self.period_s)
                };
                let rest = Complex::new(*sigma, 0.0).powi(*k)
                    * c.powi(*reldeg as i32)
                    * homogeneous(np, a, c)
                    / homogeneous(dp, a, c);
                ZFactored {
                    zm1_power: *k,
                    rest,
                }
            }
            Form::Zoh { k, num, den } => ZFactored {
                zm1_power: *k,
                rest: num.eval_complex(z) / den.eval_complex(z),
            },
        }
    }

    /// `HD(e^{jω})` in (m/s)/N.
    pub fn value(&self, omega_rad_per_sample: f64) -> Result<Complex<f64>, PassivityError> {
        self.eval(omega_rad_per_sample).value(omega_rad_per_sample)
    }

    /// The same discretization as an ordinary TF in `z`, built by the LTI toolkit
    /// (polynomial substitution or matrix exponential): an independent computation.
    pub fn tf_z(&self) -> Result<Tf, PassivityError> {
        match self.method {
            HdDiscretization::BackwardRectangular => {
                Ok(c2d_backward(&self.continuous, self.period_s))
            }
            HdDiscretization::Tustin => Ok(c2d_tustin(&self.continuous, self.period_s)),
            HdDiscretization::Zoh => c2d_zoh_factored(&self.continuous, self.period_s)
                .map(|f| f.to_tf(self.period_s))
                .ok_or_else(|| PassivityError::BadPlant("exact ZOH failed".into())),
        }
    }

    /// Largest pole modulus of `HD(z)`; below 1 means condition (a) of positive
    /// realness (no poles outside or on the unit circle) holds for this entry.
    pub fn max_pole_modulus(&self) -> Result<f64, PassivityError> {
        let t = self.tf_z()?;
        Ok(crate::lti::max_modulus(&t.poles()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hx() -> Tf {
        Tf::s(&[22.53, 0.0], &[1.0, 304.0, 304.0])
    }

    #[test]
    fn z_minus_1_is_accurate_for_small_omega() {
        let w = 1e-7;
        let d = z_minus_1(w);
        assert!((d.im - (w - w * w * w / 6.0)).abs() < 1e-22);
        assert!((d.re + 0.5 * w * w).abs() < 1e-28);
        assert_eq!(z_minus_1(2.0 * PI), Complex::new(0.0, 0.0));
        assert_eq!(z_minus_1(0.0), Complex::new(0.0, 0.0));
        assert!((reduce_omega(3.0 * PI) - PI).abs() < 1e-12);
    }

    #[test]
    fn factored_evaluation_matches_polynomial_substitution() {
        for method in [
            HdDiscretization::BackwardRectangular,
            HdDiscretization::Tustin,
            HdDiscretization::Zoh,
        ] {
            for tf in [
                hx(),
                Tf::s(&[1.7], &[0.7, 2.0]),
                Tf::s(
                    &[19.05, 2.044e4, 1.938e4, 0.0],
                    &[1.0, 1485.0, 443690.0, 866560.0, 424040.0],
                ),
            ] {
                let d = DiscreteAdmittance::new(&tf, method, 0.01).unwrap();
                let poly = d.tf_z().unwrap();
                for w in [0.05, 0.3, 1.0, 2.0, 3.0, PI] {
                    let a = d.value(w).unwrap();
                    let b = poly.freq_response(w);
                    assert!(
                        (a - b).norm() <= 1e-9 * b.norm().max(1e-12),
                        "{method:?} {tf:?} w={w}: {a} vs {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn zero_at_s0_becomes_exact_zero_at_z1() {
        let d =
            DiscreteAdmittance::new(&hx(), HdDiscretization::BackwardRectangular, 0.01).unwrap();
        assert_eq!(d.zm1_power(), 1);
        assert_eq!(d.value(0.0).unwrap(), Complex::new(0.0, 0.0));
        // HD(z)/(z − 1) → P(0)/T = (22.53/304)/0.01 at z = 1.
        let r = d.eval(0.0).rest;
        assert!((r.re - 22.53 / 304.0 / 0.01).abs() < 1e-12, "{r}");
        // A pole at s = 0 gives a pole at z = 1: an error there, not ∞.
        let mass = DiscreteAdmittance::new(
            &Tf::s(&[1.0], &[2.0, 0.0]),
            HdDiscretization::BackwardRectangular,
            0.01,
        )
        .unwrap();
        assert_eq!(mass.zm1_power(), -1);
        assert!(matches!(
            mass.value(0.0),
            Err(PassivityError::Singular { .. })
        ));
    }

    #[test]
    fn backward_poles_are_inside_the_unit_circle() {
        let d =
            DiscreteAdmittance::new(&hx(), HdDiscretization::BackwardRectangular, 0.01).unwrap();
        let r = d.max_pole_modulus().unwrap();
        assert!(r < 1.0 && r > 0.98, "{r}");
    }

    #[test]
    fn bad_inputs_are_errors() {
        let m = HdDiscretization::BackwardRectangular;
        assert!(matches!(
            DiscreteAdmittance::new(&hx(), m, 0.0),
            Err(PassivityError::BadPeriod(_))
        ));
        assert!(DiscreteAdmittance::new(&hx(), m, f64::NAN).is_err());
        assert!(DiscreteAdmittance::new(&Tf::s(&[1.0, 0.0, 0.0], &[1.0, 1.0]), m, 0.01).is_err());
        assert!(DiscreteAdmittance::new(&Tf::s(&[f64::NAN], &[1.0, 1.0]), m, 0.01).is_err());
        assert!(DiscreteAdmittance::new(&Tf::s(&[1.0], &[0.0]), m, 0.01).is_err());
        assert!(DiscreteAdmittance::new(&Tf::z(&[1.0], &[1.0, 0.5], 0.01), m, 0.01).is_err());
        assert!(DiscreteAdmittance::new(
            &Tf::s(&[1.0, 1.0], &[1.0, 1.0]),
            HdDiscretization::Zoh,
            0.01
        )
        .is_err());
    }
}
