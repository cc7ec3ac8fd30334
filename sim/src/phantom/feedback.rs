//! State feedback (2-61)..(2-63), the closed-loop state equations (2-64)/(2-65) and
//! the equilibrium torques (2-69).
//!
//! The state is `x = (θ1, θ2, θ3, θ̇1, θ̇2, θ̇3)` (rad, rad/s) and the input is
//! `τ^new` (N·m). With `τ^new = τ + K θ̇ + Γ θ` (K = diag(k), Γ = diag(γ)), the
//! motor torque is `τ = τ^new − K θ̇ − Γ θ`, and (2-60) becomes (2-64):
//!
//! `θ̈ = M⁻¹ (τ^new − N − (C + K) θ̇ − Γ θ)`.
//!
//! **(2-65) as printed swaps the roles of Γ and K + C.** It multiplies Γ by the
//! velocities `(x4, x5, x6)` and `C + K` by the angles `(x1, x2, x3)`. That
//! contradicts (2-64), from which it is said to follow. It also contradicts the
//! equilibrium conditions (2-66), `f5 = τ2^new − N2 − γ2 x2`, and the A matrix
//! (2-76), where k multiplies the velocity columns. [`ClosedLoop::rhs`] implements
//! (2-64), the consistent form.

use super::dynamics::{
    coriolis_matrix, gravity_torque, potential_energy_j, solve_mass, CoriolisForm,
};
use super::params::{FeedbackGains, PhantomParams};
use nalgebra::{Vector3, Vector6};

/// `τ^new` of (2-61)..(2-63) in N·m: `τ_i^new = τ_i + k_i θ̇_i + γ_i θ_i`, for motor
/// torques `tau_motor_nm` (N·m), angles (rad) and rates (rad/s).
pub fn tau_new(
    gains: &FeedbackGains,
    tau_motor_nm: &Vector3<f64>,
    theta: &Vector3<f64>,
    theta_dot: &Vector3<f64>,
) -> Vector3<f64> {
    Vector3::from_fn(|i, _| {
        tau_motor_nm[i]
            + gains.k_nms_per_rad[i] * theta_dot[i]
            + gains.gamma_nm_per_rad[i] * theta[i]
    })
}

/// The inverse of [`tau_new`]: the motor torque (N·m) the controller applies,
/// `τ_i = τ_i^new − k_i θ̇_i − γ_i θ_i`.
pub fn motor_torque(
    gains: &FeedbackGains,
    tau_new_nm: &Vector3<f64>,
    theta: &Vector3<f64>,
    theta_dot: &Vector3<f64>,
) -> Vector3<f64> {
    Vector3::from_fn(|i, _| {
        tau_new_nm[i] - gains.k_nms_per_rad[i] * theta_dot[i] - gains.gamma_nm_per_rad[i] * theta[i]
    })
}

/// Equilibrium input (2-69) in N·m that holds the device at rest at `theta_eq` (rad):
/// `τ1^new = γ1 θ1`, `τ2^new = N2 + γ2 θ2`, `τ3^new = N3 + γ3 θ3`.
///
/// At (0, π/4, π/4) with γ = 1 this is (0, −0.0115 + 0.7854, −0.0521 + 0.7854),
/// i.e. (2-73)..(2-75).
pub fn equilibrium_tau_new(
    p: &PhantomParams,
    gains: &FeedbackGains,
    theta_eq: &Vector3<f64>,
) -> Vector3<f64> {
    let n = gravity_torque(p, theta_eq);
    Vector3::from_fn(|i, _| n[i] + gains.gamma_nm_per_rad[i] * theta_eq[i])
}

/// The closed-loop plant of §2.3.2: parameters, feedback gains and the Coriolis form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedLoop {
    /// Physical parameters.
    pub params: PhantomParams,
    /// State-feedback gains k, γ.
    pub gains: FeedbackGains,
    /// Which C to use; it only matters away from rest.
    pub coriolis: CoriolisForm,
}

impl ClosedLoop {
    /// Thesis parameters and gains (all 1), energy-consistent Coriolis form.
    pub const THESIS: ClosedLoop = ClosedLoop {
        params: PhantomParams::THESIS,
        gains: FeedbackGains::THESIS,
        coriolis: CoriolisForm::Christoffel,
    };

    /// A closed loop from its parts.
    pub fn new(params: PhantomParams, gains: FeedbackGains, coriolis: CoriolisForm) -> ClosedLoop {
        ClosedLoop {
            params,
            gains,
            coriolis,
        }
    }

    /// Joint accelerations (rad/s²) of (2-64) for input `tau_new_nm` (N·m).
    pub fn accel(
        &self,
        theta: &Vector3<f64>,
        theta_dot: &Vector3<f64>,
        tau_new_nm: &Vector3<f64>,
    ) -> Vector3<f64> {
        let p = &self.params;
        let tau = motor_torque(&self.gains, tau_new_nm, theta, theta_dot);
        let rhs = tau
            - gravity_torque(p, theta)
            - coriolis_matrix(p, theta, theta_dot, self.coriolis) * theta_dot;
        solve_mass(p, theta, &rhs)
    }

    /// State equations `ẋ = f(x, τ^new)` of (2-64) written as (2-65) should read:
    /// `ẋ[0..3] = x[3..6]`, `ẋ[3..6] = M⁻¹(τ^new − N − (C + K) θ̇ − Γ θ)`.
    pub fn rhs(&self, x: &Vector6<f64>, tau_new_nm: &Vector3<f64>) -> Vector6<f64> {
        let theta = x.fixed_rows::<3>(0).into_owned();
        let theta_dot = x.fixed_rows::<3>(3).into_owned();
        let a = self.accel(&theta, &theta_dot, tau_new_nm);
        Vector6::new(theta_dot[0], theta_dot[1], theta_dot[2], a[0], a[1], a[2])
    }

    /// Equilibrium input (2-69) at `theta_eq` (rad); see [`equilibrium_tau_new`].
    pub fn equilibrium_tau_new(&self, theta_eq: &Vector3<f64>) -> Vector3<f64> {
        equilibrium_tau_new(&self.params, &self.gains, theta_eq)
    }

    /// Closed-loop storage function in J for the input `τ^new = τ^new_eq(θ*) + u`:
    ///
    /// `H = ½ θ̇ᵀ M θ̇ + V(θ) − V(θ*) − N(θ*)ᵀ(θ − θ*) + ½ (θ − θ*)ᵀ Γ (θ − θ*)`.
    ///
    /// With the Christoffel C, `dH/dt = θ̇ᵀ u − θ̇ᵀ K θ̇`. The feedback dissipates,
    /// and the input u supplies power. H is positive near θ* when Γ + ∂N/∂θ(θ*) > 0.
    pub fn storage_j(&self, x: &Vector6<f64>, theta_eq: &Vector3<f64>) -> f64 {
        let p = &self.params;
        let theta = x.fixed_rows::<3>(0).into_owned();
        let theta_dot = x.fixed_rows::<3>(3).into_owned();
        let e = theta - theta_eq;
        let n_eq = gravity_torque(p, theta_eq);
        let spring: f64 = (0..3)
            .map(|i| 0.5 * self.gains.gamma_nm_per_rad[i] * e[i] * e[i])
            .sum();
        super::dynamics::kinetic_energy_j(p, &theta, &theta_dot) + potential_energy_j(p, &theta)
            - potential_energy_j(p, theta_eq)
            - n_eq.dot(&e)
            + spring
    }
}

impl Default for ClosedLoop {
    fn default() -> Self {
        ClosedLoop::THESIS
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phantom::params::EQUILIBRIUM_RAD;

    #[test]
    fn feedback_round_trip() {
        let g = FeedbackGains {
            k_nms_per_rad: [0.5, 2.0, 3.0],
            gamma_nm_per_rad: [1.5, 0.2, 4.0],
        };
        let th = Vector3::new(0.1, 0.2, 0.3);
        let td = Vector3::new(-1.0, 0.5, 2.0);
        let tau = Vector3::new(0.01, -0.02, 0.03);
        let back = motor_torque(&g, &tau_new(&g, &tau, &th, &td), &th, &td);
        assert!((back - tau).norm() < 1e-15);
    }

    #[test]
    fn equilibrium_torques_are_2_73_to_2_75() {
        let sys = ClosedLoop::THESIS;
        let th = Vector3::from(EQUILIBRIUM_RAD);
        let t = sys.equilibrium_tau_new(&th);
        let q = std::f64::consts::FRAC_PI_4;
        assert_eq!(t[0], 0.0);
        assert!((t[1] - (-0.0115 + q)).abs() < 5e-5);
        assert!((t[2] - (-0.0521 + q)).abs() < 6e-5);
        let x = Vector6::new(th[0], th[1], th[2], 0.0, 0.0, 0.0);
        assert!(sys.rhs(&x, &t).norm() < 1e-12);
        assert!(sys.storage_j(&x, &th).abs() < 1e-18);
    }

    #[test]
    fn any_rest_configuration_is_an_equilibrium_2_66_to_2_69() {
        let sys = ClosedLoop::THESIS;
        for th in [[0.3, 0.1, 0.9], [-0.5, 1.0, 0.2]] {
            let th = Vector3::from(th);
            let x = Vector6::new(th[0], th[1], th[2], 0.0, 0.0, 0.0);
            for form in [CoriolisForm::Printed, CoriolisForm::Christoffel] {
                let s = ClosedLoop {
                    coriolis: form,
                    ..sys
                };
                assert!(s.rhs(&x, &s.equilibrium_tau_new(&th)).norm() < 1e-12);
            }
        }
    }

    /// `dH/dt = θ̇ᵀu − θ̇ᵀKθ̇` along the Christoffel closed loop; the printed C
    /// adds `−kc cos(θ2−θ3) θ̇2² θ̇3`.
    #[test]
    fn storage_rate_is_supplied_minus_dissipated_power() {
        let th_eq = Vector3::from(EQUILIBRIUM_RAD);
        let x = Vector6::new(0.2, 0.6, 1.1, 0.9, -1.3, 0.7);
        let u = Vector3::new(0.02, -0.01, 0.03);
        for form in [CoriolisForm::Christoffel, CoriolisForm::Printed] {
            let sys = ClosedLoop {
                coriolis: form,
                ..ClosedLoop::THESIS
            };
            let tau = sys.equilibrium_tau_new(&th_eq) + u;
            let f = sys.rhs(&x, &tau);
            let h = 1e-6;
            let rate = (sys.storage_j(&(x + f * h), &th_eq) - sys.storage_j(&(x - f * h), &th_eq))
                / (2.0 * h);
            let td = x.fixed_rows::<3>(3).into_owned();
            let k = &sys.gains.k_nms_per_rad;
            let mut expect = td.dot(&u) - (0..3).map(|i| k[i] * td[i] * td[i]).sum::<f64>();
            if form == CoriolisForm::Printed {
                expect -= sys.params.coupling_kg_m2() * (x[1] - x[2]).cos() * td[1] * td[1] * td[2];
            }
            assert!((rate - expect).abs() < 1e-8, "{form:?}: {rate} vs {expect}");
        }
    }
}
