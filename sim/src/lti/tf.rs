//! Rational transfer functions in `s` (continuous) or `z` (discrete).

use super::poly::Poly;
use nalgebra::Complex;
use serde::{Deserialize, Serialize};

/// Which variable a transfer function is written in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Domain {
    /// Continuous time, Laplace variable `s` (rad/s).
    S,
    /// Discrete time with sample period `T` in seconds, variable `z`.
    Z {
        /// Sample period in s.
        period_s: f64,
    },
}

/// A SISO rational transfer function `num/den`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tf {
    /// Numerator polynomial (ascending powers).
    pub num: Poly,
    /// Denominator polynomial (ascending powers).
    pub den: Poly,
    /// Variable and, for `z`, the sample period.
    pub domain: Domain,
}

impl Tf {
    /// Continuous-time transfer function from descending coefficients.
    pub fn s(num_desc: &[f64], den_desc: &[f64]) -> Tf {
        Tf {
            num: Poly::from_descending(num_desc),
            den: Poly::from_descending(den_desc),
            domain: Domain::S,
        }
    }

    /// Discrete-time transfer function from descending coefficients.
    pub fn z(num_desc: &[f64], den_desc: &[f64], period_s: f64) -> Tf {
        Tf {
            num: Poly::from_descending(num_desc),
            den: Poly::from_descending(den_desc),
            domain: Domain::Z { period_s },
        }
    }

    /// True when `deg num <= deg den`.
    pub fn is_proper(&self) -> bool {
        self.num.degree() <= self.den.degree() || self.num.is_zero()
    }

    /// True when `deg num < deg den` (no direct feed-through).
    pub fn is_strictly_proper(&self) -> bool {
        self.num.degree() < self.den.degree() || self.num.is_zero()
    }

    /// Value at a complex point of the variable.
    pub fn eval(&self, x: Complex<f64>) -> Complex<f64> {
        self.num.eval_complex(x) / self.den.eval_complex(x)
    }

    /// Frequency response. For `S`, `w` is in rad/s and the point is `jw`; for `Z`,
    /// `w` is in rad/sample and the point is `e^{jw}` (the thesis's convention, ch. 3).
    pub fn freq_response(&self, w: f64) -> Complex<f64> {
        match self.domain {
            Domain::S => self.eval(Complex::new(0.0, w)),
            Domain::Z { .. } => self.eval(Complex::from_polar(1.0, w)),
        }
    }

    /// Steady-state (DC) gain: value at `s = 0` or `z = 1`.
    pub fn dc_gain(&self) -> f64 {
        match self.domain {
            Domain::S => self.num.eval(0.0) / self.den.eval(0.0),
            Domain::Z { .. } => self.num.eval(1.0) / self.den.eval(1.0),
        }
    }

    /// Poles (roots of the denominator).
    pub fn poles(&self) -> Vec<Complex<f64>> {
        self.den.roots()
    }

    /// Zeros (roots of the numerator).
    pub fn zeros(&self) -> Vec<Complex<f64>> {
        self.num.roots()
    }

    /// Series connection `self · other` (same domain assumed).
    pub fn series(&self, other: &Tf) -> Tf {
        Tf {
            num: self.num.mul(&other.num),
            den: self.den.mul(&other.den),
            domain: self.domain,
        }
    }

    /// Multiplies by a constant gain.
    pub fn gain(&self, k: f64) -> Tf {
        Tf {
            num: self.num.scale(k),
            den: self.den.clone(),
            domain: self.domain,
        }
    }

    /// Normalises so that the denominator is monic.
    pub fn monic(&self) -> Tf {
        let l = self.den.leading();
        Tf {
            num: self.num.scale(1.0 / l),
            den: self.den.scale(1.0 / l),
            domain: self.domain,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_x_dc_gain_is_zero_and_poles_stable() {
        let h = Tf::s(&[22.53, 0.0], &[1.0, 304.0, 304.0]);
        assert_eq!(h.dc_gain(), 0.0);
        assert!(h.poles().iter().all(|p| p.re < 0.0));
        assert!(h.is_strictly_proper());
    }

    #[test]
    fn freq_response_first_order() {
        // 1/(s+1) at w = 1 has magnitude 1/sqrt(2) and phase -45 degrees.
        let h = Tf::s(&[1.0], &[1.0, 1.0]);
        let g = h.freq_response(1.0);
        assert!((g.norm() - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        assert!((g.arg() + std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    }
}
