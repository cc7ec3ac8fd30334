//! Rigid-body dynamics of the PHANToM Premium 1.5, §2.2.5:
//! `M(θ) θ̈ + C(θ, θ̇) θ̇ + N(θ) = τ` (2-45), with M from (2-46)..(2-50), C from
//! (2-51)..(2-57) and N from (2-58), (2-59).
//!
//! # Readings of the printed equations
//!
//! Some of the printed equations cannot be what the thesis evaluated. Its own numbers,
//! the entries of A and B in (2-76), (2-77) and the torques (2-74), (2-75), pin down
//! what it did evaluate. The readings used here (numbers in `docs/model-ch2.md`):
//!
//! * **M22 (2-47)**: printed as `¼(4 I_bexx + I_cxx + l1² m_a) + l1² m_c`, which
//!   gives 1/M22 = 397.2. Read as `¼(4 I_bexx + 4 I_cxx + 4 l1² m_a + l1² m_c)`,
//!   which gives 412.13 = B(5,2) of (2-77).
//! * **M33 (2-50)**: the printed `I_acx`, `I_dfcx` are `I_axx`, `I_dfxx`; this gives
//!   1/M33 = 1073.1 = B(6,3).
//! * **N2 (2-58)**: the printed `2 l3 m_be` is `2 l5 m_be` (l5 = −0.0368 m is the
//!   centre of mass of BE). This gives N2(π/4) = −0.0115 (2-74) and a52 = −4.748.
//! * **N3 (2-59)**: the printed `2 l2 m_a + 2 l3 m_c − 2 l6 m_d` is read as
//!   `l2 m_a + 2 l3 m_c + 2 l6 m_df` with l6 = −0.0527 m. This gives
//!   N3(π/4) = −0.0521 (2-75) and a63 = 55.96 (printed 55.945). The `l2 m_a/2` term is
//!   the one that M33's `l2² m_a/4` implies (A's centre of mass at l2/2).
//! * **C32 (2-57)**: the printed `+½ l1(l2 m_a + l3 m_c) cos(θ2 − θ3) θ̇2` has the
//!   opposite sign to the Christoffel symbols of the printed M. With it, `Ṁ − 2C`
//!   is not skew-symmetric, and the Coriolis forces do work
//!   `θ̇ᵀ(½Ṁ − C)θ̇ = −l1(l2 m_a + l3 m_c) cos(θ2 − θ3) θ̇2² θ̇3`. Every other entry
//!   of (2-51)..(2-57) equals the Christoffel form exactly. [`CoriolisForm`] offers
//!   both. C does not enter the linearization at rest, since it is quadratic in θ̇.

use super::params::PhantomParams;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Which Coriolis/centrifugal matrix to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum CoriolisForm {
    /// (2-51)..(2-57) exactly as printed (C32 with a `+` sign). `Ṁ − 2C` is not
    /// skew-symmetric, and the Coriolis terms inject power.
    Printed,
    /// The Christoffel-symbol C of the printed M: as printed, except that C32 has
    /// the opposite sign. `Ṁ − 2C` is skew-symmetric, and the Coriolis terms do no
    /// work (energy-consistent). The default.
    #[default]
    Christoffel,
}

/// Constant coefficients of M11 (2-46): `M11 = a0 + a2 cos 2θ2 + a3 cos 2θ3 +
/// kc cos θ2 sin θ3`, all in kg·m².
#[derive(Debug, Clone, Copy)]
struct M11Coefs {
    a0: f64,
    a2: f64,
    a3: f64,
    kc: f64,
}

fn m11_coefs(p: &PhantomParams) -> M11Coefs {
    let (l1, l2, l3) = (p.l1_m, p.l2_m, p.l3_m);
    let (ma, mc) = (p.m_a_kg, p.m_c_kg);
    let a0 = (4.0 * p.i_ayy_kg_m2
        + 4.0 * p.i_azz_kg_m2
        + 8.0 * p.i_baseyy_kg_m2
        + 4.0 * p.i_beyy_kg_m2
        + 4.0 * p.i_bezz_kg_m2
        + 4.0 * p.i_cyy_kg_m2
        + 4.0 * p.i_czz_kg_m2
        + 4.0 * p.i_dfyy_kg_m2
        + 4.0 * p.i_dfzz_kg_m2
        + 4.0 * l1 * l1 * ma
        + l2 * l2 * ma
        + l1 * l1 * mc
        + 4.0 * l3 * l3 * mc)
        / 8.0;
    let a2 = (4.0 * p.i_beyy_kg_m2 - 4.0 * p.i_bezz_kg_m2 + 4.0 * p.i_cyy_kg_m2
        - 4.0 * p.i_czz_kg_m2
        + l1 * l1 * (4.0 * ma + mc))
        / 8.0;
    let a3 = (4.0 * p.i_ayy_kg_m2 - 4.0 * p.i_azz_kg_m2 + 4.0 * p.i_dfyy_kg_m2
        - 4.0 * p.i_dfzz_kg_m2
        - l2 * l2 * ma
        - 4.0 * l3 * l3 * mc)
        / 8.0;
    M11Coefs {
        a0,
        a2,
        a3,
        kc: p.coupling_kg_m2(),
    }
}

/// M11 (2-46) in kg·m² at `θ` (rad).
pub fn m11(p: &PhantomParams, theta: &Vector3<f64>) -> f64 {
    let c = m11_coefs(p);
    let (t2, t3) = (theta[1], theta[2]);
    c.a0 + c.a2 * (2.0 * t2).cos() + c.a3 * (2.0 * t3).cos() + c.kc * t2.cos() * t3.sin()
}

/// M22 in kg·m², in the reading `¼(4 I_bexx + 4 I_cxx + 4 l1² m_a + l1² m_c)` of
/// (2-47). Constant.
pub fn m22(p: &PhantomParams) -> f64 {
    let l1 = p.l1_m;
    (4.0 * p.i_bexx_kg_m2 + 4.0 * p.i_cxx_kg_m2 + 4.0 * l1 * l1 * p.m_a_kg + l1 * l1 * p.m_c_kg)
        / 4.0
}

/// M22 exactly as printed in (2-47), `¼(4 I_bexx + I_cxx + l1² m_a) + l1² m_c`, in
/// kg·m². Kept only to document the typo; nothing uses it.
pub fn m22_as_printed(p: &PhantomParams) -> f64 {
    let l1 = p.l1_m;
    (4.0 * p.i_bexx_kg_m2 + p.i_cxx_kg_m2 + l1 * l1 * p.m_a_kg) / 4.0 + l1 * l1 * p.m_c_kg
}

/// M23 = M32 (2-48), (2-49) in kg·m² at `θ` (rad):
/// `−½ l1(l2 m_a + l3 m_c) sin(θ2 − θ3)`.
pub fn m23(p: &PhantomParams, theta: &Vector3<f64>) -> f64 {
    -0.5 * p.coupling_kg_m2() * (theta[1] - theta[2]).sin()
}

/// M33 in kg·m², in the reading `¼(4 I_axx + 4 I_dfxx + l2² m_a + 4 l3² m_c)` of
/// (2-50) (the printed `I_acx`, `I_dfcx` are `I_axx`, `I_dfxx`). Constant.
pub fn m33(p: &PhantomParams) -> f64 {
    let (l2, l3) = (p.l2_m, p.l3_m);
    (4.0 * p.i_axx_kg_m2 + 4.0 * p.i_dfxx_kg_m2 + l2 * l2 * p.m_a_kg + 4.0 * l3 * l3 * p.m_c_kg)
        / 4.0
}

/// Inertia matrix `M(θ)` of (2-45), in kg·m², at `θ` (rad).
pub fn mass_matrix(p: &PhantomParams, theta: &Vector3<f64>) -> Matrix3<f64> {
    let m23 = m23(p, theta);
    Matrix3::new(m11(p, theta), 0.0, 0.0, 0.0, m22(p), m23, 0.0, m23, m33(p))
}

/// Partial derivatives `(∂M11/∂θ2, ∂M11/∂θ3)` in kg·m²/rad.
fn dm11(p: &PhantomParams, theta: &Vector3<f64>) -> (f64, f64) {
    let c = m11_coefs(p);
    let (s2, c2) = theta[1].sin_cos();
    let (s3, c3) = theta[2].sin_cos();
    (
        -2.0 * c.a2 * (2.0 * theta[1]).sin() - c.kc * s2 * s3,
        -2.0 * c.a3 * (2.0 * theta[2]).sin() + c.kc * c2 * c3,
    )
}

/// Time derivative `Ṁ(θ, θ̇)` of the inertia matrix, in kg·m²/s (analytic).
pub fn mass_matrix_dot(
    p: &PhantomParams,
    theta: &Vector3<f64>,
    theta_dot: &Vector3<f64>,
) -> Matrix3<f64> {
    let (d2, d3) = dm11(p, theta);
    let m11d = d2 * theta_dot[1] + d3 * theta_dot[2];
    let m23d =
        -0.5 * p.coupling_kg_m2() * (theta[1] - theta[2]).cos() * (theta_dot[1] - theta_dot[2]);
    Matrix3::new(m11d, 0.0, 0.0, 0.0, 0.0, m23d, 0.0, m23d, 0.0)
}

/// Coriolis/centrifugal matrix `C(θ, θ̇)` of (2-45), (2-51)..(2-57), in
/// kg·m²/s (N·m·s/rad), at `θ` (rad) and `θ̇` (rad/s). See [`CoriolisForm`] for the
/// C32 sign.
pub fn coriolis_matrix(
    p: &PhantomParams,
    theta: &Vector3<f64>,
    theta_dot: &Vector3<f64>,
    form: CoriolisForm,
) -> Matrix3<f64> {
    let c = m11_coefs(p);
    let kc = c.kc;
    // The bracketed constants of (2-51)..(2-53).
    let big_p = 8.0 * c.a2; // 4I_beyy − 4I_bezz + 4I_cyy − 4I_czz + 4 l1² m_a + l1² m_c
    let big_q = -8.0 * c.a3; // −4I_ayy + 4I_azz − 4I_dfyy + 4I_dfzz + l2² m_a + 4 l3² m_c
    let (t2, t3) = (theta[1], theta[2]);
    let (s2, c2) = t2.sin_cos();
    let (s3, c3) = t3.sin_cos();
    let (w1, w2, w3) = (theta_dot[0], theta_dot[1], theta_dot[2]);
    // (2-51)
    let c11 = (-2.0 * s2 * (big_p * c2 + 2.0 * kc * s3) * w2
        + 2.0 * c3 * (2.0 * kc * c2 + big_q * s3) * w3)
        / 8.0;
    // (2-52)
    let c12 = -((big_p * (2.0 * t2).sin() + 4.0 * kc * s2 * s3) * w1) / 8.0;
    // (2-53)
    let c13 = -((-4.0 * kc * c2 * c3 - big_q * (2.0 * t3).sin()) * w1) / 8.0;
    let c23_cos = 0.5 * kc * (t2 - t3).cos();
    // (2-55)
    let c23 = c23_cos * w3;
    // (2-57), with the sign chosen by `form`.
    let c32 = match form {
        CoriolisForm::Printed => c23_cos * w2,
        CoriolisForm::Christoffel => -c23_cos * w2,
    };
    // (2-54), (2-56): C21 = −C12, C31 = −C13.
    Matrix3::new(c11, c12, c13, -c12, 0.0, c23, -c13, c32, 0.0)
}

/// The constant `½ g (2 l1 m_a + 2 l5 m_be + l1 m_c)` of N2 (2-58), in N·m.
fn n2_coef(p: &PhantomParams) -> f64 {
    0.5 * p.g_m_s2 * (2.0 * p.l1_m * p.m_a_kg + 2.0 * p.l5_m * p.m_be_kg + p.l1_m * p.m_c_kg)
}

/// The constant `½ g (l2 m_a + 2 l3 m_c + 2 l6 m_df)` of N3 (2-59), in N·m.
fn n3_coef(p: &PhantomParams) -> f64 {
    0.5 * p.g_m_s2 * (p.l2_m * p.m_a_kg + 2.0 * p.l3_m * p.m_c_kg + 2.0 * p.l6_m * p.m_df_kg)
}

/// Gravity torques `N(θ) = (0, N2, N3)` of (2-45), in N·m, at `θ` (rad), with the
/// readings `N2 = ½ g (2 l1 m_a + 2 l5 m_be + l1 m_c) cos θ2` (2-58) and
/// `N3 = ½ g (l2 m_a + 2 l3 m_c + 2 l6 m_df) sin θ3` (2-59).
pub fn gravity_torque(p: &PhantomParams, theta: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.0,
        n2_coef(p) * theta[1].cos(),
        n3_coef(p) * theta[2].sin(),
    )
}

/// Derivative `∂N/∂θ` (diagonal: N2 depends on θ2 only and N3 on θ3 only), in
/// N·m/rad.
pub fn gravity_torque_jacobian(p: &PhantomParams, theta: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(
        0.0,
        -n2_coef(p) * theta[1].sin(),
        n3_coef(p) * theta[2].cos(),
    ))
}

/// Potential energy `V(θ)` in J (up to a constant) whose gradient is `N(θ)`:
/// `V = ½ g (2 l1 m_a + 2 l5 m_be + l1 m_c) sin θ2 − ½ g (l2 m_a + 2 l3 m_c + 2 l6 m_df) cos θ3`.
pub fn potential_energy_j(p: &PhantomParams, theta: &Vector3<f64>) -> f64 {
    n2_coef(p) * theta[1].sin() - n3_coef(p) * theta[2].cos()
}

/// Kinetic energy `½ θ̇ᵀ M(θ) θ̇` in J; `θ` in rad, `θ̇` in rad/s.
pub fn kinetic_energy_j(p: &PhantomParams, theta: &Vector3<f64>, theta_dot: &Vector3<f64>) -> f64 {
    0.5 * theta_dot.dot(&(mass_matrix(p, theta) * theta_dot))
}

/// Solves `M(θ) a = r` for `a` using the block structure of M (M11 alone, then the
/// 2×2 block of M22, M23, M33). No allocation; `r` in N·m, result in rad/s².
pub fn solve_mass(p: &PhantomParams, theta: &Vector3<f64>, r: &Vector3<f64>) -> Vector3<f64> {
    let m11 = m11(p, theta);
    let m22 = m22(p);
    let m33 = m33(p);
    let m23 = m23(p, theta);
    let det = m22 * m33 - m23 * m23;
    Vector3::new(
        r[0] / m11,
        (m33 * r[1] - m23 * r[2]) / det,
        (m22 * r[2] - m23 * r[1]) / det,
    )
}

/// Open-loop forward dynamics (2-60): `θ̈ = M⁻¹(τ − N − C θ̇)` in rad/s², for
/// joint torques `τ` in N·m.
pub fn forward_dynamics(
    p: &PhantomParams,
    theta: &Vector3<f64>,
    theta_dot: &Vector3<f64>,
    tau_nm: &Vector3<f64>,
    form: CoriolisForm,
) -> Vector3<f64> {
    let rhs =
        tau_nm - gravity_torque(p, theta) - coriolis_matrix(p, theta, theta_dot, form) * theta_dot;
    solve_mass(p, theta, &rhs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phantom::params::EQUILIBRIUM_RAD;

    fn eq() -> Vector3<f64> {
        Vector3::from(EQUILIBRIUM_RAD)
    }

    fn grid() -> Vec<Vector3<f64>> {
        let mut v = Vec::new();
        for i in 0..5 {
            for j in 0..7 {
                for k in 0..7 {
                    v.push(Vector3::new(
                        -1.0 + 0.5 * i as f64,
                        -1.5 + 0.5 * j as f64,
                        -1.5 + 0.5 * k as f64,
                    ));
                }
            }
        }
        v
    }

    #[test]
    fn inverse_inertias_at_equilibrium() {
        let p = PhantomParams::THESIS;
        let m = mass_matrix(&p, &eq());
        let rel = |ours: f64, thesis: f64| ((ours - thesis) / thesis).abs();
        assert!(rel(1.0 / m[(0, 0)], 304.05) < 1e-4, "{}", 1.0 / m[(0, 0)]);
        assert!(rel(1.0 / m[(1, 1)], 412.13) < 1e-4, "{}", 1.0 / m[(1, 1)]);
        assert!(rel(1.0 / m[(2, 2)], 1073.1) < 1e-4, "{}", 1.0 / m[(2, 2)]);
        assert_eq!(m[(1, 2)], 0.0);
        // The printed (2-47) does not give 412.13.
        assert!(rel(1.0 / m22_as_printed(&p), 412.13) > 0.03);
    }

    #[test]
    fn gravity_at_equilibrium_is_2_74_2_75() {
        let p = PhantomParams::THESIS;
        let n = gravity_torque(&p, &eq());
        // Printed to 4 decimals; N3 = -0.052153 with g = 9.81 is 5.3e-5 off the
        // printed -0.0521 (-0.052135 with standard gravity).
        assert!((n[1] - -0.0115).abs() < 5e-5, "{}", n[1]);
        assert!((n[2] - -0.0521).abs() < 6e-5, "{}", n[2]);
    }

    #[test]
    fn mass_matrix_is_symmetric_positive_definite() {
        let p = PhantomParams::THESIS;
        for th in grid() {
            let m = mass_matrix(&p, &th);
            assert_eq!(m, m.transpose());
            let ev = m.symmetric_eigenvalues();
            assert!(ev.iter().all(|&e| e > 1e-4), "{th}: {ev}");
        }
    }

    #[test]
    fn gravity_is_gradient_of_potential() {
        let p = PhantomParams::THESIS;
        let h = 1e-6;
        for th in grid().into_iter().step_by(7) {
            let n = gravity_torque(&p, &th);
            let jn = gravity_torque_jacobian(&p, &th);
            for i in 0..3 {
                let mut tp = th;
                let mut tm = th;
                tp[i] += h;
                tm[i] -= h;
                let dv = (potential_energy_j(&p, &tp) - potential_energy_j(&p, &tm)) / (2.0 * h);
                assert!((dv - n[i]).abs() < 1e-9);
                let dn = (gravity_torque(&p, &tp) - gravity_torque(&p, &tm)) / (2.0 * h);
                for k in 0..3 {
                    assert!((dn[k] - jn[(k, i)]).abs() < 1e-8);
                }
            }
        }
    }

    #[test]
    fn mass_matrix_dot_matches_finite_difference() {
        let p = PhantomParams::THESIS;
        let h = 1e-6;
        let td = Vector3::new(0.3, -0.8, 1.1);
        for th in grid().into_iter().step_by(11) {
            let fd =
                (mass_matrix(&p, &(th + td * h)) - mass_matrix(&p, &(th - td * h))) / (2.0 * h);
            assert!((fd - mass_matrix_dot(&p, &th, &td)).norm() < 1e-10);
        }
    }

    /// Christoffel symbols of the first kind from M by finite differences:
    /// `C_kj = Σ_i ½(∂M_kj/∂θ_i + ∂M_ki/∂θ_j − ∂M_ij/∂θ_k) θ̇_i`.
    fn christoffel_fd(p: &PhantomParams, th: &Vector3<f64>, td: &Vector3<f64>) -> Matrix3<f64> {
        let h = 1e-6;
        let dm: Vec<Matrix3<f64>> = (0..3)
            .map(|i| {
                let mut tp = *th;
                let mut tm = *th;
                tp[i] += h;
                tm[i] -= h;
                (mass_matrix(p, &tp) - mass_matrix(p, &tm)) / (2.0 * h)
            })
            .collect();
        Matrix3::from_fn(|k, j| {
            (0..3)
                .map(|i| 0.5 * (dm[i][(k, j)] + dm[j][(k, i)] - dm[k][(i, j)]) * td[i])
                .sum()
        })
    }

    #[test]
    fn christoffel_form_is_christoffel_and_printed_differs_only_in_c32() {
        let p = PhantomParams::THESIS;
        let td = Vector3::new(0.7, -0.4, 1.3);
        for th in grid().into_iter().step_by(5) {
            let want = christoffel_fd(&p, &th, &td);
            let ours = coriolis_matrix(&p, &th, &td, CoriolisForm::Christoffel);
            assert!((want - ours).norm() < 1e-10, "{th}");
            let printed = coriolis_matrix(&p, &th, &td, CoriolisForm::Printed);
            let diff = printed - ours;
            for k in 0..3 {
                for j in 0..3 {
                    if (k, j) != (2, 1) {
                        assert_eq!(diff[(k, j)], 0.0);
                    }
                }
            }
        }
    }

    #[test]
    fn skew_symmetry_holds_for_christoffel_and_fails_for_printed() {
        let p = PhantomParams::THESIS;
        let td = Vector3::new(0.7, -0.4, 1.3);
        let mut worst_printed: f64 = 0.0;
        for th in grid() {
            let md = mass_matrix_dot(&p, &th, &td);
            let n = md - 2.0 * coriolis_matrix(&p, &th, &td, CoriolisForm::Christoffel);
            assert!((n + n.transpose()).norm() < 1e-14, "{th}");
            let np = md - 2.0 * coriolis_matrix(&p, &th, &td, CoriolisForm::Printed);
            worst_printed = worst_printed.max((np + np.transpose()).norm());
            // Power of the Coriolis terms, printed form: −kc cos(θ2−θ3) θ̇2² θ̇3.
            let power =
                td.dot(&((0.5 * md - coriolis_matrix(&p, &th, &td, CoriolisForm::Printed)) * td));
            let expect = -p.coupling_kg_m2() * (th[1] - th[2]).cos() * td[1] * td[1] * td[2];
            assert!((power - expect).abs() < 1e-14);
        }
        assert!(worst_printed > 1e-3);
    }

    #[test]
    fn solve_mass_inverts_m() {
        let p = PhantomParams::THESIS;
        let r = Vector3::new(0.01, -0.02, 0.03);
        for th in grid().into_iter().step_by(13) {
            let a = solve_mass(&p, &th, &r);
            assert!((mass_matrix(&p, &th) * a - r).norm() < 1e-15);
        }
    }
}
