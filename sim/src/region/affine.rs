//! The closed-loop polynomial as an affine function of the coupling (Ke, be).
//!
//! With both users given the same coupling, every term of `P(z)` (see
//! [`crate::netloop::charpoly`]) is either free of the coupling or linear in its
//! numerator `h(z) = (be + T·Ke) z − be`, itself linear in (Ke, be). Hence
//! `P = A + Ke·B + be·C` exactly, with `A = P(0, 0)`, `B = P(1, 0) − A`,
//! `C = P(0, 1) − A` (unnormalised polynomials). [`AffineCharPoly::new`] checks the
//! identity at a fourth point before anyone relies on it.

use crate::netloop::charpoly::{char_poly_raw, CharPolyError};
use crate::netloop::{Coupling, LoopConfig};
use crate::plant::Axis;

/// Why the affine form could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AffineError {
    /// The polynomial could not be formed.
    #[error(transparent)]
    CharPoly(#[from] CharPolyError),
    /// The check point disagrees (would be a modelling bug).
    #[error("characteristic polynomial is not affine in (Ke, be): relative error {0:e}")]
    NotAffine(f64),
}

/// `P(Ke, be) = A + Ke·B + be·C`, ascending coefficients, all of one length.
#[derive(Debug, Clone, PartialEq)]
pub struct AffineCharPoly {
    /// Coupling-free part.
    pub a: Vec<f64>,
    /// Coefficient of Ke (per N/m).
    pub b_ke: Vec<f64>,
    /// Coefficient of be (per N·s/m).
    pub c_be: Vec<f64>,
}

fn with_coupling(template: &LoopConfig, ke: f64, be: f64) -> LoopConfig {
    let mut c = template.clone();
    c.couplings = [Coupling { ke, be }; 2];
    c
}

fn padded(p: &crate::lti::Poly, len: usize) -> Vec<f64> {
    let mut v = p.coeffs().to_vec();
    v.resize(len, 0.0);
    v
}

impl AffineCharPoly {
    /// Builds the form for `template` (plants, T, VE, Ks, delays; its couplings are
    /// ignored) on `axis`.
    pub fn new(template: &LoopConfig, axis: Axis) -> Result<AffineCharPoly, AffineError> {
        let p00 = char_poly_raw(&with_coupling(template, 0.0, 0.0), axis)?;
        let p10 = char_poly_raw(&with_coupling(template, 1.0, 0.0), axis)?;
        let p01 = char_poly_raw(&with_coupling(template, 0.0, 1.0), axis)?;
        let len = p00
            .coeffs()
            .len()
            .max(p10.coeffs().len())
            .max(p01.coeffs().len());
        let a = padded(&p00, len);
        let b_ke: Vec<f64> = padded(&p10, len)
            .iter()
            .zip(&a)
            .map(|(x, y)| x - y)
            .collect();
        let c_be: Vec<f64> = padded(&p01, len)
            .iter()
            .zip(&a)
            .map(|(x, y)| x - y)
            .collect();
        let form = AffineCharPoly { a, b_ke, c_be };
        // Check at a point far from the three used.
        let (ke, be) = (737.0, 13.3);
        let direct = char_poly_raw(&with_coupling(template, ke, be), axis)?;
        let mut buf = vec![0.0; len];
        form.eval_into(ke, be, &mut buf);
        let d = padded(&direct, len);
        let scale = d
            .iter()
            .map(|x| x.abs())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let err = d
            .iter()
            .zip(&buf)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
            / scale;
        if err > 1e-9 || err.is_nan() {
            return Err(AffineError::NotAffine(err));
        }
        Ok(form)
    }

    /// Number of coefficients.
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// True when there are no coefficients.
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// Writes the ascending coefficients of `P(ke, be)` into `out` (length
    /// [`len`](Self::len)); no allocation.
    #[inline]
    pub fn eval_into(&self, ke: f64, be: f64, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate().take(self.a.len()) {
            *o = self.a[i] + ke * self.b_ke[i] + be * self.c_be[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::netloop::charpoly::char_poly;
    use crate::plant::PlantSpec;

    fn thesis(k: f64, b: f64, d: usize) -> LoopConfig {
        let c = LoopConfig::symmetric(
            PlantSpec::parse("thesis-x").unwrap(),
            0.01,
            d,
            1.0,
            17.0,
            k,
            b,
            1.0,
        );
        c.validate().unwrap();
        c
    }

    #[test]
    fn matches_the_direct_polynomial_up_to_normalisation() {
        for (k, b, d) in [(10.0, 0.0, 1), (30.0, 0.0, 2), (1.0, 0.5, 3)] {
            let t = thesis(k, b, d);
            let f = AffineCharPoly::new(&t, Axis::X).unwrap();
            for (ke, be) in [(1.0, 17.0), (322.0, 0.0), (1400.0, 25.0)] {
                let mut v = vec![0.0; f.len()];
                f.eval_into(ke, be, &mut v);
                let p = crate::lti::Poly::new(v);
                let n = crate::netloop::charpoly::normalise_thesis(&p);
                let direct = char_poly(&with_coupling(&t, ke, be), Axis::X).unwrap();
                for (x, y) in n.coeffs().iter().zip(direct.coeffs()) {
                    assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0), "{x} vs {y}");
                }
            }
        }
    }
}
