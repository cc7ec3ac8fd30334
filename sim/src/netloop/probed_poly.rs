//! The characteristic polynomial of the probed state matrix
//! ([`super::state_matrix::state_matrix`]): the prediction of a loop whose closed
//! form is not written out (the wave scheme), from the very tick code that runs.
//!
//! `det(zI − A)` is formed from the balanced matrix's Hessenberg form by the
//! Hessenberg determinant recurrence (Wilkinson 1965, §7.11; exact in exact
//! arithmetic, backward stable in practice for a balanced matrix). The structural
//! eigenvalues at z = 1 (see [`super::charpoly`], "Cancelled modes") are divided out
//! by synthetic division, their count taken from the eigenvalues within
//! [`STRUCTURAL_TOL`] of 1.

use super::config::{ConfigError, LoopConfig};
use super::state_matrix::state_matrix;
use crate::lti::Poly;
use nalgebra::{Complex, DMatrix};

/// An eigenvalue of the probed matrix this close to 1 is structural (the two modes
/// of [`super::charpoly`]'s "Cancelled modes"); it is divided out of the polynomial.
pub const STRUCTURAL_TOL: f64 = 1e-6;

/// `det(zI − A)` of a square matrix, ascending coefficients.
pub fn char_poly_of_matrix(a: &DMatrix<f64>) -> Poly {
    let n = a.nrows();
    let mut m = a.clone();
    crate::lti::eig::balance(&mut m);
    let h = m.hessenberg().h();
    // p[k] = det(zI − H[..k, ..k]).
    let mut p: Vec<Poly> = Vec::with_capacity(n + 1);
    p.push(Poly::constant(1.0));
    for k in 1..=n {
        let mut pk = p[k - 1].mul(&Poly::linear_root(h[(k - 1, k - 1)]));
        let mut prod = 1.0;
        for i in (0..k - 1).rev() {
            prod *= h[(i + 1, i)];
            if prod == 0.0 {
                break;
            }
            pk = pk.sub(&p[i].scale(h[(i, k - 1)] * prod));
        }
        p.push(pk);
    }
    p.pop().unwrap_or_else(|| Poly::constant(1.0))
}

/// The probed loop's polynomial on `axis` with its structural z = 1 factors divided
/// out, and how many were. None for a nonlinear device or an inactive axis.
pub fn probed_char_poly(
    cfg: &LoopConfig,
    axis: usize,
) -> Result<Option<(Poly, usize)>, ConfigError> {
    let Some(a) = state_matrix(cfg, axis)? else {
        return Ok(None);
    };
    let eig = crate::lti::eig::eigenvalues(&a);
    let one = Complex::new(1.0, 0.0);
    let s = eig
        .iter()
        .filter(|z| (**z - one).norm() < STRUCTURAL_TOL)
        .count();
    let mut p = char_poly_of_matrix(&a);
    for _ in 0..s {
        p = p.deflate(1.0).0;
    }
    Ok(Some((p, s)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn char_poly_of_a_companion_matrix_is_its_polynomial() {
        // Roots 0.5, −0.25, 2: z³ − 2.25 z² + 0.125 z + 0.25.
        let a = DMatrix::from_row_slice(3, 3, &[2.25, -0.125, -0.25, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        let p = char_poly_of_matrix(&a);
        let want = [0.25, 0.125, -2.25, 1.0];
        for (c, w) in p.coeffs().iter().zip(want) {
            assert!((c - w).abs() < 1e-12, "{:?}", p.coeffs());
        }
        // A full matrix: det(zI − A) of [[1, 2], [3, 4]] is z² − 5z − 2.
        let b = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 4.0]);
        let q = char_poly_of_matrix(&b);
        assert!((q.coeffs()[0] + 2.0).abs() < 1e-12 && (q.coeffs()[1] + 5.0).abs() < 1e-12);
    }
}
