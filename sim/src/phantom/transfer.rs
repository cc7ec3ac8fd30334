//! Per-axis transfer functions of §2.3.6: joint angle/torque and joint rate/torque
//! (2-80)..(2-96), then Cartesian position/force and velocity/force (2-97)..(2-102).
//!
//! # Joint transfer functions
//!
//! Each axis is taken as SISO, with the coupling ignored as the thesis does. From A
//! and B (2-80), this gives (the thesis writes the product as `CB(sI − A)⁻¹`; it means
//! `C(sI − A)⁻¹B`):
//!
//! `θ_i/τ_i^new = b_i / (s² − a_v s − a_θ)`, with `(a_θ, a_v, b_i)` =
//! `(A[3+i][i], A[3+i][3+i], B[3+i][i])`.
//!
//! At (0, π/4, π/4) the model decouples exactly (M23 = 0), so the SISO model is the
//! exact linearization there.
//!
//! # Cartesian transfer functions: the reading that reproduces (2-97)..(2-102)
//!
//! The Cartesian axes are the tool-frame (body) axes. Velocity is `v^b = J_v^b θ̇`
//! (rows 1–3 of (2-16)) and force is `τ = J_v^bᵀ F^b`. At the equilibrium J_v^b is
//! diagonal, `diag(l1 cos θ2 + l2 sin θ3, l1 cos(θ2 − θ3), l2)` = diag(0.2722, 0.215,
//! 0.17) (2-88). So each Cartesian TF is the joint TF times the square of the
//! diagonal entry, `V_i/F_i = J_ii² · θ̇_i/τ_i`:
//!
//! * x: 0.2722² · 304.05 = 22.53 (2-98);
//! * y: 0.215² · 412.13 = 19.05 (2-99), (2-100), leading coefficient;
//! * z: 0.17² · 1073.1 = 31.01 (2-101), (2-102), leading coefficient.
//!
//! The spatial-frame maps (2-89)/(2-90) would mix y and z at θ3 = π/4, and do not
//! give the printed per-axis TFs. The printed y and z TFs are not reduced. They are
//! fourth order, with the other axis's poles cancelled by near-equal zeros:
//! (s + 1072)(s + 0.9487) in y, (s + 411.2)(s + 1.014) in z. Because of the
//! rounding, the cancellation is not exact. [`derived_velocity_tf`] gives the
//! reduced second-order TFs computed from the parameters. [`thesis_velocity_tf`]
//! gives the printed rounded coefficients.

use super::feedback::ClosedLoop;
use super::kinematics::body_jacobian_translational;
use super::linearize::{linearize_at_rest, thesis_linearization, Linearization};
use super::params::{FeedbackGains, PhantomParams, EQUILIBRIUM_RAD};
use crate::lti::{Poly, Tf};
use crate::plant::Axis;
use nalgebra::Vector3;

/// Joint angle/torque TF `θ_i/τ_i^new` in rad/(N·m), from a linearization (2-80).
pub fn joint_angle_tf(lin: &Linearization, axis: Axis) -> Tf {
    let (a_theta, a_v, b) = lin.axis_entries(axis);
    Tf::s(&[b], &[1.0, -a_v, -a_theta])
}

/// Joint rate/torque TF `θ̇_i/τ_i^new = s·θ_i/τ_i^new` in rad/(s·N·m) (2-84)..(2-86).
pub fn joint_velocity_tf(lin: &Linearization, axis: Axis) -> Tf {
    let (a_theta, a_v, b) = lin.axis_entries(axis);
    Tf::s(&[b, 0.0], &[1.0, -a_v, -a_theta])
}

/// Diagonal entry `J^b_ii(θ)` of the body Jacobian (2-16) for `axis`, in m/rad:
/// `l1 cos θ2 + l2 sin θ3`, `l1 cos(θ2 − θ3)` or `l2`.
pub fn cartesian_scale_m(p: &PhantomParams, theta: &Vector3<f64>, axis: Axis) -> f64 {
    let i = axis.index();
    body_jacobian_translational(p, theta)[(i, i)]
}

/// Cartesian position/force TF `X_i/F_i = J_ii² θ_i/τ_i` in m/N for the closed loop
/// `sys` linearized at rest at `theta_eq` (rad).
pub fn cartesian_position_tf(sys: &ClosedLoop, theta_eq: &Vector3<f64>, axis: Axis) -> Tf {
    let lin = linearize_at_rest(sys, theta_eq);
    let j = cartesian_scale_m(&sys.params, theta_eq, axis);
    joint_angle_tf(&lin, axis).gain(j * j)
}

/// Cartesian velocity/force TF `V_i/F_i = J_ii² θ̇_i/τ_i` in (m/s)/N for the closed
/// loop `sys` linearized at rest at `theta_eq` (rad).
pub fn cartesian_velocity_tf(sys: &ClosedLoop, theta_eq: &Vector3<f64>, axis: Axis) -> Tf {
    let lin = linearize_at_rest(sys, theta_eq);
    let j = cartesian_scale_m(&sys.params, theta_eq, axis);
    joint_velocity_tf(&lin, axis).gain(j * j)
}

/// Joint angle/torque TF (rad/(N·m)) computed from the thesis parameters and gains at
/// (0, π/4, π/4). Compare with (2-91)..(2-93).
pub fn derived_joint_angle_tf(axis: Axis) -> Tf {
    joint_angle_tf(&thesis_linearization(), axis)
}

/// Joint rate/torque TF (rad/(s·N·m)) computed from the thesis parameters and gains
/// at (0, π/4, π/4). Compare with (2-94)..(2-96).
pub fn derived_joint_velocity_tf(axis: Axis) -> Tf {
    joint_velocity_tf(&thesis_linearization(), axis)
}

/// Cartesian position/force TF (m/N), reduced and second order, computed from the
/// thesis parameters and gains at (0, π/4, π/4). Compare with (2-97), (2-99), (2-101).
pub fn derived_position_tf(axis: Axis) -> Tf {
    cartesian_position_tf(&ClosedLoop::THESIS, &Vector3::from(EQUILIBRIUM_RAD), axis)
}

/// Cartesian velocity/force TF ((m/s)/N), reduced and second order, computed from the
/// thesis parameters and gains at (0, π/4, π/4). Compare with (2-98), (2-100), (2-102).
pub fn derived_velocity_tf(axis: Axis) -> Tf {
    cartesian_velocity_tf(&ClosedLoop::THESIS, &Vector3::from(EQUILIBRIUM_RAD), axis)
}

/// `Π (s + r)` over the printed factors, as a polynomial in s.
fn factors(roots_neg: &[f64]) -> Poly {
    roots_neg.iter().fold(Poly::constant(1.0), |acc, &r| {
        acc.mul(&Poly::linear_root(-r))
    })
}

/// The printed denominator `(s + 1072)(s + 411.2)(s + 1.014)(s + 0.9488)` of
/// (2-92), (2-93), (2-95), (2-96).
fn thesis_joint_yz_den() -> Poly {
    factors(&[1072.0, 411.2, 1.014, 0.9488])
}

/// Joint angle/torque TF as printed, (2-91)..(2-93), rad/(N·m):
/// x: `304.04/((s + 303.04)(s + 1.0033))`;
/// y: `19.0512 (s + 1072)(s + 0.9487)/((s + 1072)(s + 411.2)(s + 1.014)(s + 0.9488))`;
/// z: `31.0126 (s + 411.2)(s + 1.014)/(same)`.
///
/// The y and z gains 19.0512 and 31.0126 are l1²·412.13 and l2²·1073.1: the printed
/// "joint" TFs already include the Jacobian factor of the Cartesian TFs (2-99), (2-101).
pub fn thesis_joint_angle_tf(axis: Axis) -> Tf {
    let (num, den) = match axis {
        Axis::X => (Poly::constant(304.04), factors(&[303.04, 1.0033])),
        Axis::Y => (
            factors(&[1072.0, 0.9487]).scale(19.0512),
            thesis_joint_yz_den(),
        ),
        Axis::Z => (
            factors(&[411.2, 1.014]).scale(31.0126),
            thesis_joint_yz_den(),
        ),
    };
    Tf {
        num,
        den,
        domain: crate::lti::Domain::S,
    }
}

/// Joint angle/torque TF in the printed symbolic forms (2-81)..(2-83), rad/(N·m),
/// evaluated for arbitrary gains.
///
/// x (2-81): `30.745/(0.10112 s² + 30.745 k1 s + 30.745 γ1)`. y (2-82) and z (2-83)
/// share the fourth-order `D = 0.50185 s⁴ + (206.83 k2 + 538.53 k3) s³ + …`. The
/// numerators are `25.806(8.0148 s² + 8600 k3 s − 448.39 + 8600.6 γ3)` and
/// `537.539(1.00185 s² + 412.896 k2 s + 412.896 γ2 + 4.75676)`. These are the
/// unreduced coupled forms. D/0.50185 is the product of our y and z denominators, and
/// each numerator contains the other axis's denominator, so for every gain they
/// reduce to [`joint_angle_tf`] (tested).
pub fn thesis_joint_angle_tf_symbolic(axis: Axis, gains: &FeedbackGains) -> Tf {
    let [k1, k2, k3] = gains.k_nms_per_rad;
    let [g1, g2, g3] = gains.gamma_nm_per_rad;
    let d = [
        0.50185,
        206.83 * k2 + 538.53 * k3,
        0.22195e6 * k2 * k3 + 206.83 * g2 + 538.53 * g3 - 25.694,
        -0.11571e5 * k2 + 2557.0 * k3 + 0.22195e6 * (k3 * g2 + k2 * g3),
        -0.1157e5 * g2 + 2557.0 * g3 + 0.22195e6 * g2 * g3 - 133.31,
    ];
    match axis {
        Axis::X => Tf::s(&[30.745], &[0.10112, 30.745 * k1, 30.745 * g1]),
        Axis::Y => Tf::s(
            &[
                25.806 * 8.0148,
                25.806 * 8600.0 * k3,
                25.806 * (-448.39 + 8600.6 * g3),
            ],
            &d,
        ),
        Axis::Z => Tf::s(
            &[
                537.539 * 1.00185,
                537.539 * 412.896 * k2,
                537.539 * (412.896 * g2 + 4.75676),
            ],
            &d,
        ),
    }
}

/// Joint rate/torque TF as printed, (2-94)..(2-96): `s` times [`thesis_joint_angle_tf`].
pub fn thesis_joint_velocity_tf(axis: Axis) -> Tf {
    let h = thesis_joint_angle_tf(axis);
    Tf {
        num: h.num.shift(1),
        ..h
    }
}

/// The printed fourth-order denominator of (2-99)..(2-102).
const THESIS_YZ_DEN: [f64; 5] = [1.0, 1485.0, 443690.0, 866560.0, 424040.0];

/// Cartesian position/force TF exactly as printed (rounded), m/N:
/// (2-97) `22.53/(s² + 304 s + 304)`,
/// (2-99) `(19.05 s² + 2.044e4 s + 1.938e4)/(s⁴ + 1485 s³ + 443690 s² + 866560 s + 424040)`,
/// (2-101) `(31.01 s² + 1.278e4 s + 1.293e4)/(same)`.
pub fn thesis_position_tf(axis: Axis) -> Tf {
    match axis {
        Axis::X => Tf::s(&[22.53], &[1.0, 304.0, 304.0]),
        Axis::Y => Tf::s(&[19.05, 2.044e4, 1.938e4], &THESIS_YZ_DEN),
        Axis::Z => Tf::s(&[31.01, 1.278e4, 1.293e4], &THESIS_YZ_DEN),
    }
}

/// Cartesian velocity/force TF exactly as printed (rounded), (m/s)/N:
/// (2-98) `22.53 s/(s² + 304 s + 304)`,
/// (2-100) `(19.05 s² + 2.044e4 s + 1.938e4) s/(s⁴ + 1485 s³ + 443690 s² + 866560 s + 424040)`,
/// (2-102) `(31.01 s² + 1.278e4 s + 1.293e4) s/(same)`.
pub fn thesis_velocity_tf(axis: Axis) -> Tf {
    match axis {
        Axis::X => Tf::s(&[22.53, 0.0], &[1.0, 304.0, 304.0]),
        Axis::Y => Tf::s(&[19.05, 2.044e4, 1.938e4, 0.0], &THESIS_YZ_DEN),
        Axis::Z => Tf::s(&[31.01, 1.278e4, 1.293e4, 0.0], &THESIS_YZ_DEN),
    }
}

/// Comparison of two TFs that should describe the same axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TfComparison {
    /// Largest relative error `|H_a(jω) − H_b(jω)| / |H_b(jω)|` over a log grid of
    /// 0.01..1e5 rad/s (201 points).
    pub max_rel_freq_error: f64,
    /// Largest relative distance from each pole of `a` to the nearest pole of `b`.
    pub max_rel_pole_error: f64,
    /// Relative error of the high-frequency gain: the ratio of the leading coefficients,
    /// for TFs of equal relative degree.
    pub rel_hf_gain_error: f64,
}

/// Compares `a` against the reference `b` (see [`TfComparison`]). Both in `s`.
pub fn compare_tf(a: &Tf, b: &Tf) -> TfComparison {
    let mut max_f: f64 = 0.0;
    for k in 0..=200 {
        let w = 10f64.powf(-2.0 + 7.0 * k as f64 / 200.0);
        let ha = a.freq_response(w);
        let hb = b.freq_response(w);
        max_f = max_f.max((ha - hb).norm() / hb.norm());
    }
    let pb = b.poles();
    let mut max_p: f64 = 0.0;
    for p in a.poles() {
        let d = pb
            .iter()
            .map(|q| (p - q).norm() / q.norm().max(1e-300))
            .fold(f64::INFINITY, f64::min);
        max_p = max_p.max(d);
    }
    let hf = |t: &Tf| t.num.leading() / t.den.leading();
    TfComparison {
        max_rel_freq_error: max_f,
        max_rel_pole_error: max_p,
        rel_hf_gain_error: ((hf(a) - hf(b)) / hf(b)).abs(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted_pole_mags(t: &Tf) -> Vec<f64> {
        let mut v: Vec<f64> = t.poles().iter().map(|p| p.norm()).collect();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v
    }

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn joint_tfs_match_2_91_to_2_96_poles() {
        // (axis, printed poles slow..fast)
        let printed = [
            (Axis::X, [1.0033, 303.04]),
            (Axis::Y, [1.014, 411.2]),
            (Axis::Z, [0.9488, 1072.0]),
        ];
        for (axis, want) in printed {
            let h = derived_joint_angle_tf(axis);
            let poles = sorted_pole_mags(&h);
            assert!(h.poles().iter().all(|p| p.re < 0.0 && p.im == 0.0));
            for (ours, thesis) in poles.iter().zip(want) {
                assert!(rel(*ours, thesis) < 5e-4, "{axis:?}: {ours} vs {thesis}");
            }
            let v = derived_joint_velocity_tf(axis);
            assert_eq!(v.num.coeffs()[0], 0.0);
            assert_eq!(v.den, h.den);
        }
        // x gain: 304.04 printed, b1 = 1/M11 ours.
        let hx = derived_joint_angle_tf(Axis::X);
        assert!(rel(hx.num.coeffs()[0], 304.04) < 1e-4);
        // (2-92)/(2-93) gains are the Cartesian ones: J² b.
        let p = PhantomParams::THESIS;
        let eq = Vector3::from(EQUILIBRIUM_RAD);
        for (axis, g) in [(Axis::Y, 19.0512), (Axis::Z, 31.0126)] {
            let j = cartesian_scale_m(&p, &eq, axis);
            let ours = j * j * derived_joint_angle_tf(axis).num.coeffs()[0];
            assert!(rel(ours, g) < 1e-4, "{axis:?}: {ours}");
        }
    }

    #[test]
    fn symbolic_forms_2_81_to_2_83_reduce_to_ours_for_any_gains() {
        let th = Vector3::from(EQUILIBRIUM_RAD);
        for gains in [
            FeedbackGains::THESIS,
            FeedbackGains {
                k_nms_per_rad: [1.0, 2.0, 0.5],
                gamma_nm_per_rad: [2.0, 1.0, 3.0],
            },
        ] {
            let sys = ClosedLoop {
                gains,
                ..ClosedLoop::THESIS
            };
            let lin = linearize_at_rest(&sys, &th);
            for axis in Axis::ALL {
                let c = compare_tf(
                    &joint_angle_tf(&lin, axis),
                    &thesis_joint_angle_tf_symbolic(axis, &gains),
                );
                assert!(c.max_rel_freq_error < 1e-3, "{axis:?} {gains:?}: {c:?}");
            }
        }
    }

    #[test]
    fn printed_joint_tfs_reduce_to_ours() {
        for axis in Axis::ALL {
            let p = PhantomParams::THESIS;
            let eq = Vector3::from(EQUILIBRIUM_RAD);
            let j = cartesian_scale_m(&p, &eq, axis);
            let scale = if axis == Axis::X { 1.0 } else { j * j };
            let ours = derived_joint_velocity_tf(axis).gain(scale);
            let c = compare_tf(&ours, &thesis_joint_velocity_tf(axis));
            assert!(c.max_rel_freq_error < 2e-3, "{axis:?}: {c:?}");
        }
    }

    #[test]
    fn cartesian_gains_are_22_53_19_05_31_01() {
        for (axis, g) in [(Axis::X, 22.53), (Axis::Y, 19.05), (Axis::Z, 31.01)] {
            let h = derived_velocity_tf(axis);
            assert_eq!(h.num.degree(), 1);
            assert_eq!(h.den.degree(), 2);
            assert_eq!(h.dc_gain(), 0.0);
            assert!(
                rel(h.num.leading(), g) < 3e-4,
                "{axis:?}: {}",
                h.num.leading()
            );
            let x = derived_position_tf(axis);
            assert!(rel(x.num.leading(), g) < 3e-4);
        }
    }

    #[test]
    fn derived_matches_printed_cartesian_tfs() {
        for axis in Axis::ALL {
            let c = compare_tf(&derived_velocity_tf(axis), &thesis_velocity_tf(axis));
            assert!(c.max_rel_freq_error < 2e-3, "{axis:?}: {c:?}");
            assert!(c.max_rel_pole_error < 5e-4, "{axis:?}: {c:?}");
            assert!(c.rel_hf_gain_error < 3e-4, "{axis:?}: {c:?}");
            let c = compare_tf(&derived_position_tf(axis), &thesis_position_tf(axis));
            assert!(c.max_rel_freq_error < 2e-3, "{axis:?}: {c:?}");
        }
    }

    #[test]
    fn printed_tfs_are_exactly_the_printed_coefficients() {
        let y = thesis_velocity_tf(Axis::Y);
        assert_eq!(y.num.descending(), vec![19.05, 2.044e4, 1.938e4, 0.0]);
        assert_eq!(y.den.descending(), THESIS_YZ_DEN.to_vec());
        let z = thesis_velocity_tf(Axis::Z);
        assert_eq!(z.num.descending(), vec![31.01, 1.278e4, 1.293e4, 0.0]);
        let x = thesis_velocity_tf(Axis::X);
        assert_eq!(x.num.descending(), vec![22.53, 0.0]);
        assert_eq!(x.den.descending(), vec![1.0, 304.0, 304.0]);
        // The printed 4th-order denominator is the product of our y and z denominators.
        let prod = derived_velocity_tf(Axis::Y)
            .den
            .mul(&derived_velocity_tf(Axis::Z).den);
        for (a, b) in prod.descending().iter().zip(THESIS_YZ_DEN) {
            assert!(rel(*a, b) < 3e-4, "{a} vs {b}");
        }
    }
}
