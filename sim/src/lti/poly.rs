//! Real polynomials with coefficients stored in **ascending** powers.
//!
//! `Poly::new(vec![c0, c1, c2])` is `c0 + c1·x + c2·x²`. The variable is `s` or
//! `z` depending on context; the type does not care.

use nalgebra::{Complex, DMatrix};
use serde::{Deserialize, Serialize};

/// A real polynomial, coefficients in ascending powers (`coeffs[i]` multiplies `x^i`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Poly {
    coeffs: Vec<f64>,
}

impl Poly {
    /// Builds from ascending coefficients; trailing (highest-power) exact zeros are dropped.
    pub fn new(mut coeffs: Vec<f64>) -> Self {
        while coeffs.len() > 1 && coeffs[coeffs.len() - 1] == 0.0 {
            coeffs.pop();
        }
        if coeffs.is_empty() {
            coeffs.push(0.0);
        }
        Poly { coeffs }
    }

    /// Builds from descending coefficients (`[a_n, …, a_0]`), the way papers print them.
    pub fn from_descending(desc: &[f64]) -> Self {
        Poly::new(desc.iter().rev().copied().collect())
    }

    /// The constant polynomial `c`.
    pub fn constant(c: f64) -> Self {
        Poly::new(vec![c])
    }

    /// The monomial `x^n`.
    pub fn monomial(n: usize) -> Self {
        let mut c = vec![0.0; n + 1];
        c[n] = 1.0;
        Poly::new(c)
    }

    /// `x - r`.
    pub fn linear_root(r: f64) -> Self {
        Poly::new(vec![-r, 1.0])
    }

    /// Ascending coefficients.
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// Descending coefficients `[a_n, …, a_0]`.
    pub fn descending(&self) -> Vec<f64> {
        self.coeffs.iter().rev().copied().collect()
    }

    /// Degree (the zero polynomial has degree 0).
    pub fn degree(&self) -> usize {
        self.coeffs.len() - 1
    }

    /// Leading (highest-power) coefficient.
    pub fn leading(&self) -> f64 {
        self.coeffs[self.coeffs.len() - 1]
    }

    /// True when every coefficient is exactly zero.
    pub fn is_zero(&self) -> bool {
        self.coeffs.iter().all(|&c| c == 0.0)
    }

    /// Evaluates at a real point (Horner).
    pub fn eval(&self, x: f64) -> f64 {
        self.coeffs.iter().rev().fold(0.0, |acc, &c| acc * x + c)
    }

    /// Evaluates at a complex point (Horner).
    pub fn eval_complex(&self, x: Complex<f64>) -> Complex<f64> {
        self.coeffs
            .iter()
            .rev()
            .fold(Complex::new(0.0, 0.0), |acc, &c| acc * x + c)
    }

    /// Sum of absolute coefficients: the scale used for relative tolerances.
    pub fn l1_norm(&self) -> f64 {
        self.coeffs.iter().map(|c| c.abs()).sum()
    }

    /// Multiplies every coefficient by `k`.
    pub fn scale(&self, k: f64) -> Poly {
        Poly::new(self.coeffs.iter().map(|c| c * k).collect())
    }

    /// Product of two polynomials.
    pub fn mul(&self, other: &Poly) -> Poly {
        let mut out = vec![0.0; self.coeffs.len() + other.coeffs.len() - 1];
        for (i, a) in self.coeffs.iter().enumerate() {
            for (j, b) in other.coeffs.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        Poly::new(out)
    }

    /// Sum of two polynomials.
    pub fn add(&self, other: &Poly) -> Poly {
        let n = self.coeffs.len().max(other.coeffs.len());
        let mut out = vec![0.0; n];
        for (i, c) in self.coeffs.iter().enumerate() {
            out[i] += c;
        }
        for (i, c) in other.coeffs.iter().enumerate() {
            out[i] += c;
        }
        Poly::new(out)
    }

    /// Difference `self - other`.
    pub fn sub(&self, other: &Poly) -> Poly {
        self.add(&other.scale(-1.0))
    }

    /// `self^n`.
    pub fn pow(&self, n: usize) -> Poly {
        (0..n).fold(Poly::constant(1.0), |acc, _| acc.mul(self))
    }

    /// Multiplies by `x^n` (shifts coefficients up).
    pub fn shift(&self, n: usize) -> Poly {
        let mut c = vec![0.0; n];
        c.extend_from_slice(&self.coeffs);
        Poly::new(c)
    }

    /// Derivative.
    pub fn derivative(&self) -> Poly {
        if self.coeffs.len() == 1 {
            return Poly::constant(0.0);
        }
        Poly::new(
            self.coeffs
                .iter()
                .enumerate()
                .skip(1)
                .map(|(i, c)| c * i as f64)
                .collect(),
        )
    }

    /// Divides by `(x - r)` (synthetic division). Returns quotient and remainder.
    pub fn deflate(&self, r: f64) -> (Poly, f64) {
        let n = self.coeffs.len();
        if n == 1 {
            return (Poly::constant(0.0), self.coeffs[0]);
        }
        let mut q = vec![0.0; n - 1];
        let mut acc = 0.0;
        for i in (0..n).rev() {
            acc = acc * r + self.coeffs[i];
            if i > 0 {
                q[i - 1] = acc;
            }
        }
        (Poly::new(q), acc)
    }

    /// If the constant coefficient is exactly zero, returns the polynomial divided by `x`.
    /// This is how a structural zero at `s = 0` (a velocity transfer function) is
    /// factored out exactly, without a numerical root search.
    pub fn strip_x_factor(&self) -> Option<Poly> {
        if self.coeffs.len() > 1 && self.coeffs[0] == 0.0 {
            Some(Poly::new(self.coeffs[1..].to_vec()))
        } else {
            None
        }
    }

    /// Roots as the eigenvalues of the companion matrix (the method of `numpy.roots`).
    ///
    /// Leading zero coefficients must not be present (they are removed by `new`).
    /// Exact zero roots (zero low-order coefficients) are split off first.
    pub fn roots(&self) -> Vec<Complex<f64>> {
        let mut c: &[f64] = &self.coeffs;
        let mut out = Vec::new();
        while c.len() > 1 && c[0] == 0.0 {
            out.push(Complex::new(0.0, 0.0));
            c = &c[1..];
        }
        let n = c.len() - 1;
        if n == 0 {
            return out;
        }
        let lead = c[n];
        let mut m = DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            m[(0, j)] = -c[n - 1 - j] / lead;
        }
        for i in 1..n {
            m[(i, i - 1)] = 1.0;
        }
        out.extend(super::eig::eigenvalues(&m));
        out
    }

    /// Builds the monic polynomial with the given roots (complex roots must come in
    /// conjugate pairs; the imaginary part of the result is discarded).
    pub fn from_roots(roots: &[Complex<f64>]) -> Poly {
        let mut c = vec![Complex::new(1.0, 0.0)];
        for r in roots {
            let mut next = vec![Complex::new(0.0, 0.0); c.len() + 1];
            for (i, a) in c.iter().enumerate() {
                next[i + 1] += a;
                next[i] -= a * r;
            }
            c = next;
        }
        Poly::new(c.iter().map(|x| x.re).collect())
    }
}

/// Largest modulus among the roots (0 for a constant polynomial).
pub fn max_modulus(roots: &[Complex<f64>]) -> f64 {
    roots.iter().map(|r| r.norm()).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn multiply_and_evaluate() {
        let a = Poly::from_descending(&[1.0, 2.0]); // x + 2
        let b = Poly::from_descending(&[1.0, -3.0]); // x - 3
        let p = a.mul(&b); // x² - x - 6
        assert_eq!(p.descending(), vec![1.0, -1.0, -6.0]);
        assert_eq!(p.eval(3.0), 0.0);
        assert_eq!(p.eval(0.0), -6.0);
    }

    #[test]
    fn roots_of_known_quadratic() {
        let p = Poly::from_descending(&[1.0, 304.0, 304.0]);
        let mut r: Vec<f64> = p.roots().iter().map(|c| c.re).collect();
        r.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert!((r[0] + 302.9966887).abs() < 1e-6, "{r:?}");
        assert!((r[1] + 1.0033113).abs() < 1e-6, "{r:?}");
    }

    #[test]
    fn deflate_exact_root() {
        let p = Poly::from_descending(&[2.0, -3.0, 1.0]); // 2x²-3x+1 = (2x-1)(x-1)
        let (q, rem) = p.deflate(1.0);
        assert_eq!(rem, 0.0);
        assert_eq!(q.descending(), vec![2.0, -1.0]);
    }

    #[test]
    fn from_roots_round_trip() {
        let roots = [
            Complex::new(0.5, 0.25),
            Complex::new(0.5, -0.25),
            Complex::new(-0.3, 0.0),
        ];
        let p = Poly::from_roots(&roots);
        for r in roots {
            assert!(p.eval_complex(r).norm() < 1e-14);
        }
    }

    #[test]
    fn strip_structural_zero() {
        let p = Poly::from_descending(&[22.53, 0.0]);
        assert_eq!(p.strip_x_factor().unwrap().descending(), vec![22.53]);
        assert!(Poly::from_descending(&[1.0, 1.0])
            .strip_x_factor()
            .is_none());
    }
}
