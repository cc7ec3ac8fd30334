//! State-space models and their conversion to transfer functions.

use super::poly::Poly;
use super::tf::{Domain, Tf};
use nalgebra::{DMatrix, DVector};

/// A SISO state-space model `x' = A x + B u`, `y = C x + D u` (or its discrete analogue).
#[derive(Debug, Clone, PartialEq)]
pub struct Ss {
    /// State matrix, n×n.
    pub a: DMatrix<f64>,
    /// Input vector, n.
    pub b: DVector<f64>,
    /// Output row, n.
    pub c: DVector<f64>,
    /// Feed-through.
    pub d: f64,
}

impl Ss {
    /// Controllable canonical realization of a proper transfer function.
    ///
    /// Returns `None` when `tf` is improper or its denominator is zero.
    pub fn from_tf(tf: &Tf) -> Option<Ss> {
        if !tf.is_proper() || tf.den.is_zero() {
            return None;
        }
        let lead = tf.den.leading();
        let den = tf.den.scale(1.0 / lead);
        let num = tf.num.scale(1.0 / lead);
        let n = den.degree();
        let d = if num.degree() == n && !num.is_zero() {
            num.coeffs()[n]
        } else {
            0.0
        };
        // Strictly proper remainder: num - d·den.
        let rem = num.sub(&den.scale(d));
        let mut a = DMatrix::zeros(n, n);
        for i in 0..n.saturating_sub(1) {
            a[(i, i + 1)] = 1.0;
        }
        for j in 0..n {
            a[(n - 1, j)] = -den.coeffs()[j];
        }
        let mut b = DVector::zeros(n);
        if n > 0 {
            b[n - 1] = 1.0;
        }
        let mut c = DVector::zeros(n);
        for j in 0..n {
            c[j] = rem.coeffs().get(j).copied().unwrap_or(0.0);
        }
        Some(Ss { a, b, c, d })
    }

    /// State dimension.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Transfer function `C adj(xI - A) B / det(xI - A) + D` via Faddeev–LeVerrier.
    pub fn to_tf(&self, domain: Domain) -> Tf {
        let (den, adj) = faddeev_leverrier(&self.a);
        let n = self.order();
        // num(x) = sum_k (C M_k B) x^{n-1-k} + D den(x)
        let mut num = vec![0.0; n.max(1)];
        for (k, m) in adj.iter().enumerate() {
            let v = self.c.dot(&(m * &self.b));
            num[n - 1 - k] = v;
        }
        let num = Poly::new(num).add(&den.scale(self.d));
        Tf { num, den, domain }
    }
}

/// Faddeev–LeVerrier: returns the characteristic polynomial `det(xI - A)` (monic,
/// ascending) and the matrices `M_1..M_n` with `adj(xI - A) = Σ_k M_{k+1} x^{n-1-k}`.
pub fn faddeev_leverrier(a: &DMatrix<f64>) -> (Poly, Vec<DMatrix<f64>>) {
    let n = a.nrows();
    let mut coeffs = vec![0.0; n + 1];
    coeffs[n] = 1.0;
    let mut ms = Vec::with_capacity(n);
    let mut m = DMatrix::<f64>::identity(n, n);
    for k in 1..=n {
        if k > 1 {
            let prev_c = coeffs[n - k + 1];
            m = a * &m + DMatrix::<f64>::identity(n, n) * prev_c;
        }
        ms.push(m.clone());
        let am = a * &m;
        coeffs[n - k] = -am.trace() / k as f64;
    }
    (Poly::new(coeffs), ms)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn realization_round_trip() {
        let h = Tf::s(&[22.53, 0.0], &[1.0, 304.0, 304.0]);
        let ss = Ss::from_tf(&h).unwrap();
        let back = ss.to_tf(Domain::S);
        for (a, b) in back.num.coeffs().iter().zip(h.num.coeffs()) {
            assert!((a - b).abs() < 1e-12);
        }
        for (a, b) in back.den.coeffs().iter().zip(h.den.coeffs()) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn char_poly_of_known_matrix() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -3.0]);
        let (p, _) = faddeev_leverrier(&a);
        assert_eq!(p.descending(), vec![1.0, 3.0, 2.0]);
    }
}
