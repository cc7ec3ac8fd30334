//! Numerical linearization of the closed loop (2-64) at an equilibrium,
//! `A = ∂f/∂x` (2-70) and `B = ∂f/∂τ^new` (2-71), by central differences.
//!
//! The step is [`FD_STEP`] = 1e-5 in every coordinate: rad for angles, rad/s for rates,
//! N·m for torques. f is smooth (trigonometric), so the truncation error is
//! O(h²) ≈ 1e-10 relative. The round-off error is about ε·|f|/h ≈ 1e-8 absolute, for
//! entries of size 1..1e3. f is affine in τ^new, so B is exact to round-off.
//!
//! At (0, π/4, π/4) the result reproduces (2-76)/(2-77) with one correction. The
//! printed A has `−304.05 γ1` in row 3, column 1, where ∂θ̇3/∂θ1 = 0. It belongs to
//! row 4 (∂θ̈1/∂θ1), as in rows 5 and 6 (a52, a63), and as (2-81) requires.

use super::feedback::ClosedLoop;
use super::params::EQUILIBRIUM_RAD;
use crate::plant::Axis;
use nalgebra::{Matrix6, Matrix6x3, Vector3, Vector6};

/// Central-difference step: 1e-5 rad, rad/s or N·m.
pub const FD_STEP: f64 = 1e-5;

/// Linearized closed loop `δẋ = A δx + B δτ^new` about `(x_eq, τ^new_eq)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linearization {
    /// State matrix A (6×6) of (2-70), (2-76). Units 1/s, 1/s² as implied by x.
    pub a: Matrix6<f64>,
    /// Input matrix B (6×3) of (2-71), (2-77), in rad/(s²·N·m) on rows 4–6.
    pub b: Matrix6x3<f64>,
    /// Equilibrium state (rad, rad/s).
    pub x_eq: Vector6<f64>,
    /// Equilibrium input τ^new (N·m).
    pub tau_new_eq_nm: Vector3<f64>,
    /// `|f(x_eq, τ^new_eq)|`: how far the point is from an equilibrium (0 when exact).
    pub residual: f64,
}

impl Linearization {
    /// Entries of the per-axis SISO model for `axis` (i = 0, 1, 2): `(a_θ, a_v, b)` =
    /// `(A[3+i][i], A[3+i][3+i], B[3+i][i])`, so `θ̈_i ≈ a_θ θ_i + a_v θ̇_i + b τ_i`.
    pub fn axis_entries(&self, axis: Axis) -> (f64, f64, f64) {
        let i = axis.index();
        (
            self.a[(3 + i, i)],
            self.a[(3 + i, 3 + i)],
            self.b[(3 + i, i)],
        )
    }

    /// Largest |entry| of A and B that couples different axes: the terms the SISO
    /// model of §2.3.6 neglects. At (0, π/4, π/4) these are zero up to round-off,
    /// because M23 ∝ sin(θ2 − θ3) = 0 there.
    pub fn max_cross_axis_coupling(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for r in 3..6 {
            let ri = r - 3;
            for c in 0..6 {
                if c % 3 != ri {
                    worst = worst.max(self.a[(r, c)].abs());
                }
            }
            for c in 0..3 {
                if c != ri {
                    worst = worst.max(self.b[(r, c)].abs());
                }
            }
        }
        worst
    }
}

/// Linearizes `sys` at the state `x_eq` and input `tau_new_eq_nm` by central
/// differences with step [`FD_STEP`].
pub fn linearize(
    sys: &ClosedLoop,
    x_eq: &Vector6<f64>,
    tau_new_eq_nm: &Vector3<f64>,
) -> Linearization {
    let h = FD_STEP;
    let mut a = Matrix6::zeros();
    for j in 0..6 {
        let mut xp = *x_eq;
        let mut xm = *x_eq;
        xp[j] += h;
        xm[j] -= h;
        let d = (sys.rhs(&xp, tau_new_eq_nm) - sys.rhs(&xm, tau_new_eq_nm)) / (2.0 * h);
        a.set_column(j, &d);
    }
    let mut b = Matrix6x3::zeros();
    for j in 0..3 {
        let mut tp = *tau_new_eq_nm;
        let mut tm = *tau_new_eq_nm;
        tp[j] += h;
        tm[j] -= h;
        let d = (sys.rhs(x_eq, &tp) - sys.rhs(x_eq, &tm)) / (2.0 * h);
        b.set_column(j, &d);
    }
    Linearization {
        a,
        b,
        x_eq: *x_eq,
        tau_new_eq_nm: *tau_new_eq_nm,
        residual: sys.rhs(x_eq, tau_new_eq_nm).norm(),
    }
}

/// Linearizes at rest at `theta_eq` (rad), with the equilibrium input (2-69).
pub fn linearize_at_rest(sys: &ClosedLoop, theta_eq: &Vector3<f64>) -> Linearization {
    let x = Vector6::new(theta_eq[0], theta_eq[1], theta_eq[2], 0.0, 0.0, 0.0);
    linearize(sys, &x, &sys.equilibrium_tau_new(theta_eq))
}

/// The linearization of §2.3.5: thesis parameters and gains, at (0, π/4, π/4).
pub fn thesis_linearization() -> Linearization {
    linearize_at_rest(&ClosedLoop::THESIS, &Vector3::from(EQUILIBRIUM_RAD))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phantom::dynamics::{gravity_torque_jacobian, mass_matrix};
    use crate::phantom::params::{FeedbackGains, PhantomParams, G_STANDARD_M_S2};

    fn rel(ours: f64, thesis: f64) -> f64 {
        ((ours - thesis) / thesis).abs()
    }

    /// The printed entries of (2-76)/(2-77), with γ = k = 1.
    fn thesis_entries() -> [(&'static str, (usize, usize), f64); 6] {
        [
            ("A(4,4) = -304.05 k1", (3, 3), -304.05),
            ("A(5,5) = -412.13 k2", (4, 4), -412.13),
            ("A(6,6) = -1073.1 k3", (5, 5), -1073.1),
            ("A(4,1) = -304.05 g1", (3, 0), -304.05),
            ("A(5,2) = a52 = -4.748 - 412.13 g2", (4, 1), -4.748 - 412.13),
            ("A(6,3) = a63 = 55.945 - 1073.1 g3", (5, 2), 55.945 - 1073.1),
        ]
    }

    #[test]
    fn matches_2_76_and_2_77() {
        let lin = thesis_linearization();
        assert!(lin.residual < 1e-12);
        for (name, (r, c), v) in thesis_entries() {
            let e = rel(lin.a[(r, c)], v);
            assert!(e < 1e-4, "{name}: ours {} rel {e:e}", lin.a[(r, c)]);
        }
        for (i, v) in [304.05, 412.13, 1073.1].into_iter().enumerate() {
            assert!(rel(lin.b[(3 + i, i)], v) < 1e-4);
        }
        // Kinematic rows.
        for i in 0..3 {
            assert!((lin.a[(i, 3 + i)] - 1.0).abs() < 1e-9);
        }
        // Row 3 (index 2) has no -304.05 γ1: the printed entry belongs to row 4.
        assert!(lin.a[(2, 0)].abs() < 1e-9);
        assert!(lin.max_cross_axis_coupling() < 1e-6);
    }

    /// The gravity parts of a52 and a63, separated from the γ terms.
    #[test]
    fn gravity_entries_a52_a63() {
        let lin = thesis_linearization();
        let a52g = lin.a[(4, 1)] + lin.b[(4, 1)];
        let a63g = lin.a[(5, 2)] + lin.b[(5, 2)];
        assert!(rel(a52g, -4.748) < 1e-3, "a52 gravity part {a52g}");
        assert!(rel(a63g, 55.945) < 1e-3, "a63 gravity part {a63g}");
        // With standard gravity both come within 2e-5.
        let sys = ClosedLoop {
            params: PhantomParams::THESIS.with_gravity(G_STANDARD_M_S2),
            ..ClosedLoop::THESIS
        };
        let lin = linearize_at_rest(&sys, &Vector3::from(EQUILIBRIUM_RAD));
        let a52g = lin.a[(4, 1)] + lin.b[(4, 1)];
        let a63g = lin.a[(5, 2)] + lin.b[(5, 2)];
        assert!(rel(a52g, -4.748) < 2e-5, "{a52g}");
        assert!(rel(a63g, 55.945) < 2e-5, "{a63g}");
    }

    /// Numerical A agrees with the analytic decoupled form
    /// `A[3+i][i] = −(∂N_i/∂θ_i + γ_i)/M_ii`, `A[3+i][3+i] = −k_i/M_ii`, `B = 1/M_ii`.
    #[test]
    fn numerical_matches_analytic_for_other_gains() {
        let gains = FeedbackGains {
            k_nms_per_rad: [0.3, 2.0, 0.7],
            gamma_nm_per_rad: [4.0, 0.5, 1.2],
        };
        let sys = ClosedLoop {
            gains,
            ..ClosedLoop::THESIS
        };
        let th = Vector3::from(EQUILIBRIUM_RAD);
        let lin = linearize_at_rest(&sys, &th);
        let m = mass_matrix(&sys.params, &th);
        let dn = gravity_torque_jacobian(&sys.params, &th);
        for i in 0..3 {
            let mi = 1.0 / m[(i, i)];
            assert!(
                rel(
                    lin.a[(3 + i, i)],
                    -(dn[(i, i)] + gains.gamma_nm_per_rad[i]) * mi
                ) < 1e-8
            );
            assert!(rel(lin.a[(3 + i, 3 + i)], -gains.k_nms_per_rad[i] * mi) < 1e-8);
            assert!(rel(lin.b[(3 + i, i)], mi) < 1e-9);
        }
    }

    #[test]
    fn off_equilibrium_point_has_coupling() {
        // Away from θ2 = θ3, M23 ≠ 0 couples the y and z axes.
        let lin = linearize_at_rest(&ClosedLoop::THESIS, &Vector3::new(0.0, 0.9, 0.3));
        assert!(lin.residual < 1e-12);
        assert!(lin.max_cross_axis_coupling() > 1.0);
    }
}
