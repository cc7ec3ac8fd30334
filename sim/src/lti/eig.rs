//! Eigenvalues of a real square matrix, robustly: balance first (LAPACK `dgebal`'s
//! diagonal scaling by powers of 2, which changes no eigenvalue and no bit of
//! precision), then a Schur decomposition with a bounded iteration count.
//!
//! nalgebra's `complex_eigenvalues` neither balances nor reports non-convergence:
//! on rare, badly scaled matrices (seen here: a loop state matrix with entries from
//! 1e-6 to 1e3) it returned NaN. Balancing is what `numpy.linalg.eigvals` (LAPACK
//! `dgeev`) does by default.

use nalgebra::{Complex, DMatrix};

/// Balances `m` in place: `D⁻¹ m D` with D diagonal (powers of 2) so that each
/// row and its column have similar 1-norms.
pub fn balance(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    if n < 2 {
        return;
    }
    for _sweep in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0f64, 0.0f64);
            for j in 0..n {
                if j != i {
                    c += m[(j, i)].abs();
                    r += m[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            let s = c + r;
            let mut f = 1.0f64;
            let (mut cc, rr) = (c, r);
            while cc < rr / 2.0 {
                f *= 2.0;
                cc *= 4.0;
            }
            while cc > rr * 2.0 {
                f /= 2.0;
                cc /= 4.0;
            }
            if (c * f + r / f) < 0.95 * s {
                converged = false;
                for j in 0..n {
                    m[(i, j)] /= f;
                    m[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
}

/// Most Schur (QR) iterations per attempt. Every iteration here is capped:
/// nalgebra's `complex_eigenvalues` iterates without a bound, and on a matrix with a
/// NaN or infinite entry (`--period 1e300`) it never returned (issue #13).
pub const MAX_SCHUR_ITERATIONS: usize = 100_000;

/// Eigenvalues of `m` (balanced, then Schur). Falls back to the unbalanced matrix if
/// the Schur iteration does not converge; entries are NaN if both fail, and at once
/// (no iteration) if `m` has a NaN or infinite entry.
pub fn eigenvalues(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let nan = || vec![Complex::new(f64::NAN, f64::NAN); m.nrows()];
    if m.iter().any(|x| !x.is_finite()) {
        return nan();
    }
    let finite = |e: &[Complex<f64>]| e.iter().all(|z| z.re.is_finite() && z.im.is_finite());
    let mut b = m.clone();
    balance(&mut b);
    for a in [b, m.clone()] {
        if let Some(s) = a.try_schur(f64::EPSILON, MAX_SCHUR_ITERATIONS) {
            let e: Vec<Complex<f64>> = s.complex_eigenvalues().iter().copied().collect();
            if finite(&e) {
                return e;
            }
        }
    }
    nan()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_non_finite_matrix_gives_nan_at_once_not_a_hang() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let m = DMatrix::from_row_slice(2, 2, &[1.0, bad, 0.5, 2.0]);
            let e = eigenvalues(&m);
            assert_eq!(e.len(), 2);
            assert!(e.iter().all(|z| z.re.is_nan()), "{e:?}");
        }
        // A finite matrix still gets its eigenvalues (the guard is not a constant).
        let m = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 3.0]);
        let mut e: Vec<f64> = eigenvalues(&m).iter().map(|z| z.re).collect();
        e.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(e, vec![2.0, 3.0]);
    }

    #[test]
    fn balancing_keeps_eigenvalues() {
        // Q·diag(1, 2, 3)·Qᵀ with Q a rotation (dense, eigenvalues 1, 2, 3), then a
        // diagonal similarity with scales 1e-6..1e6.
        let (c, s) = (0.6f64, 0.8f64);
        let q = DMatrix::from_row_slice(3, 3, &[c, -s, 0.0, s * c, c * c, -s, s * s, s * c, c]);
        let a = &q
            * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 2.0, 3.0]))
            * q.transpose();
        let d = [1e-6, 1.0, 1e6];
        let mut m = a.clone();
        for i in 0..3 {
            for j in 0..3 {
                m[(i, j)] = a[(i, j)] * d[j] / d[i];
            }
        }
        let mut e: Vec<f64> = eigenvalues(&m).iter().map(|z| z.re).collect();
        e.sort_by(|a, b| a.partial_cmp(b).unwrap());
        for (x, y) in e.iter().zip([1.0, 2.0, 3.0]) {
            assert!((x - y).abs() < 1e-9, "{e:?}");
        }
        let mut b = m.clone();
        balance(&mut b);
        let size = |a: &DMatrix<f64>| a.iter().map(|x| x.abs()).fold(0.0, f64::max);
        assert!(
            size(&b) < 1e-3 * size(&m),
            "balancing undoes the scaling: {b}"
        );
    }
}
