//! The full nonlinear 3-DOF PHANToM as a [`Device`]: dynamics (2-45) with the state
//! feedback (2-61)..(2-63), and the equilibrium (gravity) feed-forward (2-69). The
//! device rests at (0, π/4, π/4) with zero force. It is integrated by fixed-step RK4.
//!
//! # Force and velocity maps
//!
//! These use the same reading as [`crate::phantom::transfer`]. Cartesian forces and
//! velocities are tool-frame (body) components. `J_v^b(θ)` is the translational
//! block of (2-16):
//!
//! * input: `τ^new = τ^new_eq + J_v^b(θ)ᵀ F` (F in N per axis, τ in N·m), with
//!   `τ^new_eq` from (2-69) at the rest configuration;
//! * output: `v = J_v^b(θ) θ̇` (m/s per axis).
//!
//! The two maps are power-conjugate (`F·v = τ·θ̇`). At rest J_v^b is diagonal, so for
//! small motions axis i follows `J_ii² θ̇_i/τ_i`, i.e.
//! [`crate::phantom::transfer::derived_velocity_tf`]. J_v^b is evaluated at the
//! current θ at every RK4 stage, so large motions couple the axes (through
//! `−l1 sin(θ2 − θ3)` and through M23 and C).
//!
//! Motor torque is `τ = τ^new − K θ̇ − Γ θ = N(θ*) + J_v^bᵀ F − K θ̇ − Γ (θ − θ*)`.
//! This is PD control about θ* plus gravity compensation at θ*.

use super::feedback::ClosedLoop;
use super::kinematics::body_jacobian_translational;
use super::params::EQUILIBRIUM_RAD;
use crate::plant::Device;
use nalgebra::{Vector3, Vector6};

/// Why a [`PhantomNonlinear`] could not be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum NonlinearConfigError {
    /// The tick period must be finite and > 0 s.
    #[error("tick period must be finite and > 0 s (got {0})")]
    BadPeriod(f64),
    /// At least one RK4 sub-step per tick is needed.
    #[error("substeps must be >= 1")]
    ZeroSubsteps,
    /// The rest configuration must be finite.
    #[error("rest configuration must be finite")]
    BadRest,
}

/// Nonlinear PHANToM Premium 1.5 under the thesis state feedback, with force (N) in
/// and velocity (m/s) out per Cartesian axis. Steps without allocating.
#[derive(Debug, Clone, PartialEq)]
pub struct PhantomNonlinear {
    sys: ClosedLoop,
    period_s: f64,
    substeps: usize,
    h_s: f64,
    axes_active: [bool; 3],
    theta_eq_rad: Vector3<f64>,
    tau_new_eq_nm: Vector3<f64>,
    /// `(θ, θ̇)` in rad, rad/s.
    x: Vector6<f64>,
}

impl PhantomNonlinear {
    /// Thesis parameters, gains (all 1), Christoffel C, at rest at (0, π/4, π/4).
    /// `period_s` is the tick (s), `substeps` the RK4 steps per tick, and
    /// `axes_active[i]` whether axis i takes force and reports velocity.
    pub fn new(
        period_s: f64,
        substeps: usize,
        axes_active: [bool; 3],
    ) -> Result<PhantomNonlinear, NonlinearConfigError> {
        PhantomNonlinear::with_model(
            ClosedLoop::THESIS,
            Vector3::from(EQUILIBRIUM_RAD),
            period_s,
            substeps,
            axes_active,
        )
    }

    /// Any closed loop (parameters, gains, Coriolis form), at rest at
    /// `theta_eq_rad`, with the equilibrium feed-forward (2-69) for that point.
    pub fn with_model(
        sys: ClosedLoop,
        theta_eq_rad: Vector3<f64>,
        period_s: f64,
        substeps: usize,
        axes_active: [bool; 3],
    ) -> Result<PhantomNonlinear, NonlinearConfigError> {
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(NonlinearConfigError::BadPeriod(period_s));
        }
        if substeps == 0 {
            return Err(NonlinearConfigError::ZeroSubsteps);
        }
        if !theta_eq_rad.iter().all(|v| v.is_finite()) {
            return Err(NonlinearConfigError::BadRest);
        }
        let tau_new_eq_nm = sys.equilibrium_tau_new(&theta_eq_rad);
        Ok(PhantomNonlinear {
            sys,
            period_s,
            substeps,
            h_s: period_s / substeps as f64,
            axes_active,
            theta_eq_rad,
            tau_new_eq_nm,
            x: rest_state(&theta_eq_rad),
        })
    }

    /// The closed-loop model.
    pub fn model(&self) -> &ClosedLoop {
        &self.sys
    }

    /// Tick period in s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// RK4 sub-steps per tick.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// Which axes take force and report velocity.
    pub fn axes_active(&self) -> [bool; 3] {
        self.axes_active
    }

    /// Rest configuration θ* in rad.
    pub fn rest_rad(&self) -> Vector3<f64> {
        self.theta_eq_rad
    }

    /// Equilibrium input τ^new_eq (2-69) in N·m.
    pub fn equilibrium_tau_new_nm(&self) -> Vector3<f64> {
        self.tau_new_eq_nm
    }

    /// State `(θ1, θ2, θ3, θ̇1, θ̇2, θ̇3)` in rad and rad/s.
    pub fn state(&self) -> Vector6<f64> {
        self.x
    }

    /// Overwrites the state (rad, rad/s).
    pub fn set_state(&mut self, x: Vector6<f64>) {
        self.x = x;
    }

    /// Returns to rest at θ*.
    pub fn reset(&mut self) {
        self.x = rest_state(&self.theta_eq_rad);
    }

    /// Joint angles θ in rad.
    pub fn joint_angles_rad(&self) -> Vector3<f64> {
        self.x.fixed_rows::<3>(0).into_owned()
    }

    /// Joint rates θ̇ in rad/s.
    pub fn joint_rates_rad_s(&self) -> Vector3<f64> {
        self.x.fixed_rows::<3>(3).into_owned()
    }

    /// Tool-frame tip velocity `J_v^b(θ) θ̇` in m/s, on every axis (no masking).
    pub fn tip_velocity_body_m_s(&self) -> Vector3<f64> {
        body_jacobian_translational(&self.sys.params, &self.joint_angles_rad())
            * self.joint_rates_rad_s()
    }

    /// Closed-loop storage function (J) about θ*; see [`ClosedLoop::storage_j`]. With
    /// the Christoffel C and zero force it does not increase.
    pub fn storage_j(&self) -> f64 {
        self.sys.storage_j(&self.x, &self.theta_eq_rad)
    }

    /// Joint input `τ^new = τ^new_eq + J_v^b(θ)ᵀ F` (N·m) for the force `force_n` (N,
    /// tool-frame, inactive axes already zeroed) at state `x`.
    fn tau_new(&self, x: &Vector6<f64>, force_n: &Vector3<f64>) -> Vector3<f64> {
        let theta = x.fixed_rows::<3>(0).into_owned();
        self.tau_new_eq_nm
            + body_jacobian_translational(&self.sys.params, &theta).transpose() * force_n
    }

    fn f(&self, x: &Vector6<f64>, force_n: &Vector3<f64>) -> Vector6<f64> {
        self.sys.rhs(x, &self.tau_new(x, force_n))
    }

    fn masked(&self, v: [f64; 3]) -> Vector3<f64> {
        Vector3::from_fn(|i, _| if self.axes_active[i] { v[i] } else { 0.0 })
    }
}

fn rest_state(theta: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(theta[0], theta[1], theta[2], 0.0, 0.0, 0.0)
}

impl Device for PhantomNonlinear {
    fn velocity(&self) -> [f64; 3] {
        let v = self.tip_velocity_body_m_s();
        let m = self.masked([v[0], v[1], v[2]]);
        [m[0], m[1], m[2]]
    }

    fn step(&mut self, force_n: [f64; 3]) {
        let f = self.masked(force_n);
        let h = self.h_s;
        let mut x = self.x;
        for _ in 0..self.substeps {
            let k1 = self.f(&x, &f);
            let k2 = self.f(&(x + k1 * (0.5 * h)), &f);
            let k3 = self.f(&(x + k2 * (0.5 * h)), &f);
            let k4 = self.f(&(x + k3 * h), &f);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        self.x = x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::{zoh_ss, Ss};
    use crate::phantom::transfer::derived_velocity_tf;
    use crate::plant::Axis;

    const T: f64 = 1e-3;

    /// Response of the ZOH-discretized derived TF to a held step `f` (N), sampled at
    /// the start of each tick like [`Device::velocity`].
    fn linear_step(axis: Axis, f: f64, ticks: usize) -> Vec<f64> {
        let ss = Ss::from_tf(&derived_velocity_tf(axis)).unwrap();
        let z = zoh_ss(&ss, T);
        let mut x = nalgebra::DVector::zeros(ss.order());
        let mut out = Vec::with_capacity(ticks);
        for _ in 0..ticks {
            out.push(z.c.dot(&x) + z.d * f);
            x = &z.phi * &x + &z.gamma * f;
        }
        out
    }

    fn nonlinear_step(
        axis: Axis,
        f: f64,
        ticks: usize,
        substeps: usize,
    ) -> (Vec<f64>, PhantomNonlinear) {
        let mut dev = PhantomNonlinear::new(T, substeps, [true; 3]).unwrap();
        let mut force = [0.0; 3];
        force[axis.index()] = f;
        let mut out = Vec::with_capacity(ticks);
        for _ in 0..ticks {
            out.push(dev.velocity()[axis.index()]);
            dev.step(force);
        }
        (out, dev)
    }

    /// max |a − b| / max |b|.
    pub(crate) fn rel_traj_error(a: &[f64], b: &[f64]) -> f64 {
        let num = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let den = b.iter().map(|y| y.abs()).fold(0.0, f64::max);
        num / den
    }

    #[test]
    fn rejects_bad_configuration() {
        assert_eq!(
            PhantomNonlinear::new(0.0, 1, [true; 3]).unwrap_err(),
            NonlinearConfigError::BadPeriod(0.0)
        );
        assert!(PhantomNonlinear::new(f64::NAN, 1, [true; 3]).is_err());
        assert_eq!(
            PhantomNonlinear::new(T, 0, [true; 3]).unwrap_err(),
            NonlinearConfigError::ZeroSubsteps
        );
        assert!(PhantomNonlinear::with_model(
            ClosedLoop::THESIS,
            Vector3::new(f64::NAN, 0.0, 0.0),
            T,
            1,
            [true; 3]
        )
        .is_err());
    }

    #[test]
    fn rests_at_equilibrium_with_zero_force() {
        let mut dev = PhantomNonlinear::new(T, 2, [true; 3]).unwrap();
        let x0 = dev.state();
        for _ in 0..5000 {
            // Only round-off of τ_eq − Γθ* = N(θ*) moves it.
            assert!(dev.velocity().iter().all(|v| v.abs() < 1e-15));
            dev.step([0.0; 3]);
        }
        assert!((dev.state() - x0).norm() < 1e-12, "{}", dev.state() - x0);
    }

    #[test]
    fn small_force_steps_match_derived_linear_tfs() {
        for axis in Axis::ALL {
            let ticks = 3000;
            let lin = linear_step(axis, 1e-3, ticks);
            let (nl, _) = nonlinear_step(axis, 1e-3, ticks, 4);
            let e = rel_traj_error(&nl, &lin);
            assert!(e < 1e-3, "{axis:?}: relative error {e:e}");
        }
    }

    #[test]
    fn single_axis_force_does_not_move_other_axes_to_first_order() {
        let (_, dev) = nonlinear_step(Axis::X, 1e-3, 500, 4);
        let v = dev.tip_velocity_body_m_s();
        assert!(v[1].abs() < 1e-9 && v[2].abs() < 1e-9, "{v}");
    }

    #[test]
    fn inactive_axes_ignore_force_and_report_zero() {
        let mut dev = PhantomNonlinear::new(T, 2, [true, false, true]).unwrap();
        for _ in 0..100 {
            dev.step([0.0, 1.0, 0.0]);
        }
        assert_eq!(dev.velocity()[1], 0.0);
        assert!(dev.velocity().iter().all(|v| v.abs() < 1e-15));
        assert!((dev.joint_angles_rad() - dev.rest_rad()).norm() < 1e-12);
        // Motion with a hidden velocity component still reads 0 on the inactive axis.
        let mut x = dev.state();
        x[4] = 0.5;
        dev.set_state(x);
        assert_eq!(dev.velocity()[1], 0.0);
        assert!(dev.tip_velocity_body_m_s()[1] > 0.0);
        dev.reset();
        assert_eq!(dev.state(), rest_state(&dev.rest_rad()));
    }

    /// Zero force: the storage function never increases, and a displaced, moving device
    /// returns to rest. With force: over a tick, the storage change is at most the
    /// supplied work `F·∫v dt` (the feedback only dissipates).
    #[test]
    fn energy_is_dissipated() {
        let mut dev = PhantomNonlinear::new(T, 4, [true; 3]).unwrap();
        let mut x = dev.state();
        x[0] += 0.2;
        x[1] -= 0.1;
        x[2] += 0.15;
        x[3] = 2.0;
        x[4] = -3.0;
        x[5] = 4.0;
        dev.set_state(x);
        let mut h = dev.storage_j();
        let h0 = h;
        assert!(h0 > 0.0);
        for _ in 0..20_000 {
            dev.step([0.0; 3]);
            let hn = dev.storage_j();
            assert!(hn <= h + 1e-12 * h0, "storage rose: {h} -> {hn}");
            h = hn;
        }
        assert!(h < 1e-3 * h0, "{h} vs {h0}");

        // Supplied work bound, with a sizeable force (nonlinear regime): the storage
        // gained is the work done minus what the feedback dissipated.
        dev.reset();
        let f = [2.0, -1.5, 1.0];
        let fv = Vector3::from(f);
        let mut work = 0.0;
        let mut v0 = dev.tip_velocity_body_m_s();
        for n in 0..2000 {
            dev.step(f);
            let v1 = dev.tip_velocity_body_m_s();
            // Trapezoidal estimate of the supplied work over the tick.
            work += fv.dot(&(v0 + v1)) * 0.5 * T;
            v0 = v1;
            if n % 100 == 99 {
                let gained = dev.storage_j();
                assert!(
                    gained > 0.0 && gained < work,
                    "tick {n}: H {gained} vs work {work}"
                );
            }
        }
    }

    #[test]
    fn printed_coriolis_form_also_runs() {
        let sys = ClosedLoop {
            coriolis: crate::phantom::dynamics::CoriolisForm::Printed,
            ..ClosedLoop::THESIS
        };
        let mut dev =
            PhantomNonlinear::with_model(sys, Vector3::from(EQUILIBRIUM_RAD), T, 4, [true; 3])
                .unwrap();
        for _ in 0..1000 {
            dev.step([1e-3, 1e-3, 1e-3]);
        }
        assert!(dev.state().iter().all(|v| v.is_finite()));
    }
}
