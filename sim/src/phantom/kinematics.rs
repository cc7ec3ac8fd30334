//! Kinematics of the PHANToM Premium 1.5, §2.2.1–2.2.3: forward kinematics (2-6)..(2-9),
//! inverse kinematics (2-10)..(2-14), body Jacobian (2-16) and the hybrid velocity and
//! torque maps (2-17), (2-18).
//!
//! Conventions (Murray–Li–Sastry, Figure 2-1): joint angles `θ = (θ1, θ2, θ3)` in rad;
//! positions in m, in the spatial frame, whose origin is the tip position at θ = 0.
//! The axis-2 centre (the shoulder) is at `(0, l2, −l1)`.

use super::params::PhantomParams;
use nalgebra::{Matrix3, Matrix3x6, Matrix4, Matrix6x3, Vector3, Vector6};

/// Why [`inverse`] has no solution.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// A coordinate of the requested position is NaN or infinite.
    #[error("position is not finite")]
    NonFinite,
    /// The distance `r` (2-12) from the axis-2 centre `(0, l2, −l1)` is outside
    /// `[|l1 − l2|, l1 + l2]`, so the two links cannot reach it.
    #[error("position out of reach: r = {r_m} m, reachable range [{min_m}, {max_m}] m")]
    OutOfReach {
        /// Distance r of (2-12), in m.
        r_m: f64,
        /// Smallest reachable r, |l1 − l2| in m.
        min_m: f64,
        /// Largest reachable r, l1 + l2 in m.
        max_m: f64,
    },
}

/// Position and orientation of the tool frame, the two blocks of `g_st(θ)` (2-6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation `R(θ)` of (2-7) (tool frame to spatial frame).
    pub rotation: Matrix3<f64>,
    /// Tip position `P(θ)` of (2-9), in m.
    pub position_m: Vector3<f64>,
}

/// Rotation `R(θ) = e^{ω̂1 θ1} e^{ω̂3 θ3}` of (2-7); `θ` in rad (θ2 does not enter).
pub fn rotation(theta: &Vector3<f64>) -> Matrix3<f64> {
    let (s1, c1) = theta[0].sin_cos();
    let (s3, c3) = theta[2].sin_cos();
    Matrix3::new(c1, -s1 * s3, c3 * s1, 0.0, c3, s3, -s1, -c1 * s3, c1 * c3)
}

/// Tip position `P(θ)` in m, the last column of (2-9); `θ` in rad.
pub fn position_m(p: &PhantomParams, theta: &Vector3<f64>) -> Vector3<f64> {
    let (l1, l2) = (p.l1_m, p.l2_m);
    let (s1, c1) = theta[0].sin_cos();
    let (s2, c2) = theta[1].sin_cos();
    let (s3, c3) = theta[2].sin_cos();
    let reach = l1 * c2 + l2 * s3;
    Vector3::new(s1 * reach, l2 - l2 * c3 + l1 * s2, -l1 + c1 * reach)
}

/// Forward kinematics (2-9): rotation (2-7) and tip position (m) at `θ` (rad).
pub fn forward(p: &PhantomParams, theta: &Vector3<f64>) -> Pose {
    Pose {
        rotation: rotation(theta),
        position_m: position_m(p, theta),
    }
}

/// The homogeneous transform `g_st(θ)` of (2-6)/(2-9), translation in m.
pub fn gst(p: &PhantomParams, theta: &Vector3<f64>) -> Matrix4<f64> {
    let pose = forward(p, theta);
    let mut g = Matrix4::identity();
    g.fixed_view_mut::<3, 3>(0, 0).copy_from(&pose.rotation);
    g.fixed_view_mut::<3, 1>(0, 3).copy_from(&pose.position_m);
    g
}

/// Inverse kinematics (2-10)..(2-14): joint angles (rad) that put the tip at
/// `position_m` (m).
///
/// Returns the configuration of Figure 2-2, the one with `θ3 − θ2 ∈ [−π/2, π/2]`,
/// `θ1 ∈ (−π, π]` and `l1 cos θ2 + l2 sin θ3 ≥ 0`. Arguments of `acos` are clamped to `[−1, 1]`
/// only after the reach check, which absorbs rounding at the workspace boundary.
/// Never panics; NaN or infinite input gives [`KinematicsError::NonFinite`].
pub fn inverse(
    p: &PhantomParams,
    position_m: &Vector3<f64>,
) -> Result<Vector3<f64>, KinematicsError> {
    if !position_m.iter().all(|v| v.is_finite()) {
        return Err(KinematicsError::NonFinite);
    }
    let (l1, l2) = (p.l1_m, p.l2_m);
    let (px, py, pz) = (position_m[0], position_m[1], position_m[2]);
    let zc = pz + l1;
    let yc = py - l2;
    // (2-10)
    let theta1 = px.atan2(zc);
    // (2-11), (2-12)
    let d = px.hypot(zc);
    let r = d.hypot(yc);
    let min_m = (l1 - l2).abs();
    let max_m = l1 + l2;
    let tol = 1e-12 * max_m;
    if !(r > 0.0 && r >= min_m - tol && r <= max_m + tol) {
        return Err(KinematicsError::OutOfReach {
            r_m: r,
            min_m,
            max_m,
        });
    }
    let clamp = |x: f64| x.clamp(-1.0, 1.0);
    // (2-13)
    let theta2 = clamp((l1 * l1 + r * r - l2 * l2) / (2.0 * l1 * r)).acos() + yc.atan2(d);
    // (2-14)
    let theta3 = theta2 + clamp((l1 * l1 + l2 * l2 - r * r) / (2.0 * l1 * l2)).acos()
        - std::f64::consts::FRAC_PI_2;
    let theta = Vector3::new(theta1, theta2, theta3);
    if theta.iter().all(|v| v.is_finite()) {
        Ok(theta)
    } else {
        Err(KinematicsError::NonFinite)
    }
}

/// Translational block of the body Jacobian (rows 1–3 of (2-16)): maps joint rates
/// (rad/s) to the tip velocity expressed in the tool frame (m/s), `v^b = J_v^b θ̇`.
/// Its entries are in m/rad.
pub fn body_jacobian_translational(p: &PhantomParams, theta: &Vector3<f64>) -> Matrix3<f64> {
    let (l1, l2) = (p.l1_m, p.l2_m);
    let (s23, c23) = (theta[1] - theta[2]).sin_cos();
    Matrix3::new(
        l1 * theta[1].cos() + l2 * theta[2].sin(),
        0.0,
        0.0,
        0.0,
        l1 * c23,
        0.0,
        0.0,
        -l1 * s23,
        l2,
    )
}

/// Body Jacobian `J^b(θ)` of (2-16), 6×3: rows 1–3 translational (m/rad), rows 4–6
/// angular (rad/rad), `V^b = J^b θ̇`.
pub fn body_jacobian(p: &PhantomParams, theta: &Vector3<f64>) -> Matrix6x3<f64> {
    let mut j = Matrix6x3::zeros();
    j.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&body_jacobian_translational(p, theta));
    let (s3, c3) = theta[2].sin_cos();
    j[(3, 2)] = -1.0;
    j[(4, 0)] = c3;
    j[(5, 0)] = s3;
    j
}

/// `diag(R, R)·J^b(θ)`, the matrix printed as (2-89): joint rates (rad/s) to the
/// hybrid velocity (m/s, rad/s) of (2-17).
pub fn hybrid_velocity_map(p: &PhantomParams, theta: &Vector3<f64>) -> Matrix6x3<f64> {
    let r = rotation(theta);
    let jb = body_jacobian(p, theta);
    let mut out = Matrix6x3::zeros();
    out.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(r * jb.fixed_view::<3, 3>(0, 0)));
    out.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(r * jb.fixed_view::<3, 3>(3, 0)));
    out
}

/// Hybrid velocity (2-17): `V^h = diag(R, R) J^b θ̇`. The first three entries are
/// the tip velocity in spatial coordinates (m/s), the last three the angular velocity
/// (rad/s). `θ` in rad, `θ̇` in rad/s.
pub fn hybrid_velocity(
    p: &PhantomParams,
    theta: &Vector3<f64>,
    theta_dot: &Vector3<f64>,
) -> Vector6<f64> {
    hybrid_velocity_map(p, theta) * theta_dot
}

/// `J^bᵀ(θ)·diag(Rᵀ, Rᵀ)`, the matrix printed as (2-90): hybrid wrench (N, N·m) to
/// joint torques (N·m).
pub fn hybrid_torque_map(p: &PhantomParams, theta: &Vector3<f64>) -> Matrix3x6<f64> {
    hybrid_velocity_map(p, theta).transpose()
}

/// Joint torques (N·m) that counteract the hybrid wrench `F^h` (force in N, moment in
/// N·m, both in spatial coordinates at the tool origin), equation (2-18):
/// `τ = J^bᵀ diag(Rᵀ, Rᵀ) F^h`.
pub fn joint_torque_from_hybrid_wrench(
    p: &PhantomParams,
    theta: &Vector3<f64>,
    wrench: &Vector6<f64>,
) -> Vector3<f64> {
    hybrid_torque_map(p, theta) * wrench
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phantom::params::EQUILIBRIUM_RAD;

    fn eq() -> Vector3<f64> {
        Vector3::from(EQUILIBRIUM_RAD)
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn ik_fk_round_trip() {
        let p = PhantomParams::THESIS;
        let thetas = [
            [0.0, 0.785, 0.785],
            [0.3, 0.2, 0.5],
            [-0.6, 1.0, 0.4],
            [0.9, -0.3, 0.1],
            [-0.2, 0.5, 1.2],
            [0.0, 0.0, 0.0],
        ];
        for t in thetas {
            let th = Vector3::from(t);
            let pos = position_m(&p, &th);
            let back = inverse(&p, &pos).unwrap();
            let pos2 = position_m(&p, &back);
            assert!((pos - pos2).norm() < 1e-12, "{t:?}: {pos} vs {pos2}");
            // Inside the nominal configuration the angles themselves come back too.
            assert!((back - th).norm() < 1e-9, "{t:?}: {back}");
        }
        // Positions chosen in Cartesian space.
        for pos in [
            Vector3::new(0.05, 0.1, -0.05),
            Vector3::new(-0.1, 0.2, 0.0),
            Vector3::new(0.0, 0.15, 0.1),
        ] {
            let th = inverse(&p, &pos).unwrap();
            assert!((position_m(&p, &th) - pos).norm() < 1e-12);
        }
    }

    #[test]
    fn ik_rejects_bad_input_without_panicking() {
        let p = PhantomParams::THESIS;
        assert_eq!(
            inverse(&p, &Vector3::new(f64::NAN, 0.0, 0.0)),
            Err(KinematicsError::NonFinite)
        );
        assert_eq!(
            inverse(&p, &Vector3::new(f64::INFINITY, 0.0, 0.0)),
            Err(KinematicsError::NonFinite)
        );
        assert!(matches!(
            inverse(&p, &Vector3::new(1.0, 0.0, 0.0)),
            Err(KinematicsError::OutOfReach { .. })
        ));
        // The axis-2 centre itself (r = 0) and a point too close to it.
        assert!(matches!(
            inverse(&p, &Vector3::new(0.0, p.l2_m, -p.l1_m)),
            Err(KinematicsError::OutOfReach { .. })
        ));
        assert!(matches!(
            inverse(&p, &Vector3::new(0.01, p.l2_m, -p.l1_m)),
            Err(KinematicsError::OutOfReach { .. })
        ));
        // Fully stretched arm (boundary) is reachable.
        let th = Vector3::new(0.2, 0.3, 0.3 + std::f64::consts::FRAC_PI_2);
        let pos = position_m(&p, &th);
        let back = inverse(&p, &pos).unwrap();
        assert!((position_m(&p, &back) - pos).norm() < 1e-7);
    }

    #[test]
    fn rotation_at_equilibrium_is_2_87() {
        let r = rotation(&eq());
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let want = Matrix3::new(1.0, 0.0, 0.0, 0.0, s, s, 0.0, -s, s);
        assert!((r - want).norm() < 1e-15);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-15);
    }

    #[test]
    #[allow(clippy::approx_constant)] // 0.7071 is the thesis's printed value
    fn jacobian_at_equilibrium_is_2_88_to_2_90() {
        let p = PhantomParams::THESIS;
        let j = body_jacobian(&p, &eq());
        // (2-88), printed to 4 digits.
        let printed = [
            [0.2722, 0.0, 0.0],
            [0.0, 0.2150, 0.0],
            [0.0, 0.0, 0.17],
            [0.0, 0.0, -1.0],
            [0.7071, 0.0, 0.0],
            [0.7071, 0.0, 0.0],
        ];
        for (i, row) in printed.iter().enumerate() {
            for (k, v) in row.iter().enumerate() {
                assert!(close(j[(i, k)], *v, 5e-5), "J^b({i},{k}) = {}", j[(i, k)]);
            }
        }
        // (2-89)
        let h = hybrid_velocity_map(&p, &eq());
        let printed = [
            [0.2722, 0.0, 0.0],
            [0.0, 0.1520, 0.1202],
            [0.0, -0.1520, 0.1202],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
        ];
        for (i, row) in printed.iter().enumerate() {
            for (k, v) in row.iter().enumerate() {
                assert!(close(h[(i, k)], *v, 5e-5), "RJ({i},{k}) = {}", h[(i, k)]);
            }
        }
        // (2-90) is the transpose of (2-89).
        let t = hybrid_torque_map(&p, &eq());
        assert!((t - h.transpose()).norm() == 0.0);
        assert!(close(t[(0, 4)], 1.0, 1e-15));
        assert!(close(t[(2, 3)], -1.0, 1e-15));
    }

    /// `J^b` of (2-16) agrees with the definition (2-15) evaluated by finite
    /// differences of `g_st` (2-9).
    #[test]
    fn jacobian_matches_definition_2_15() {
        let p = PhantomParams::THESIS;
        let h = 1e-6;
        for t in [[0.0, 0.785, 0.785], [0.4, -0.2, 0.9], [-1.0, 0.6, 0.1]] {
            let th = Vector3::from(t);
            let g = gst(&p, &th);
            let ginv = g.try_inverse().unwrap();
            let j = body_jacobian(&p, &th);
            for i in 0..3 {
                let mut tp = th;
                let mut tm = th;
                tp[i] += h;
                tm[i] -= h;
                let dg = (gst(&p, &tp) - gst(&p, &tm)) / (2.0 * h);
                let xi = ginv * dg;
                // vee: translational part in column 3, angular part from the skew block.
                let v = Vector3::new(xi[(0, 3)], xi[(1, 3)], xi[(2, 3)]);
                let w = Vector3::new(xi[(2, 1)], xi[(0, 2)], xi[(1, 0)]);
                for k in 0..3 {
                    assert!(close(j[(k, i)], v[k], 1e-8), "{t:?} v col {i}");
                    assert!(close(j[(3 + k, i)], w[k], 1e-8), "{t:?} w col {i}");
                }
            }
        }
    }

    /// (2-17) and (2-18) are power-conjugate: `F^h · V^h = τ · θ̇`.
    #[test]
    fn velocity_and_torque_maps_are_dual() {
        let p = PhantomParams::THESIS;
        let th = Vector3::new(0.3, 0.5, 0.2);
        let td = Vector3::new(0.7, -1.1, 0.4);
        let f = Vector6::new(1.0, -2.0, 0.5, 0.1, 0.0, -0.3);
        let v = hybrid_velocity(&p, &th, &td);
        let tau = joint_torque_from_hybrid_wrench(&p, &th, &f);
        assert!(close(f.dot(&v), tau.dot(&td), 1e-14));
        // Translational hybrid velocity is dP/dt.
        let h = 1e-6;
        let dp = (position_m(&p, &(th + td * h)) - position_m(&p, &(th - td * h))) / (2.0 * h);
        assert!((dp - v.fixed_rows::<3>(0)).norm() < 1e-9);
    }
}
