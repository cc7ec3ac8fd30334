//! PHANToM Premium 1.5 model (chapter 2 of the thesis).
//!
//! | file | thesis | content |
//! |---|---|---|
//! | [`params`] | (2-19)..(2-44), §2.3.1, §2.3.5, App. A | SI parameters, gains k, γ, equilibrium, 8.5 N |
//! | [`kinematics`] | (2-1)..(2-18), (2-87)..(2-90) | forward/inverse kinematics, body Jacobian, hybrid maps |
//! | [`dynamics`] | (2-45)..(2-60) | M(θ), C(θ, θ̇), N(θ), forward dynamics |
//! | [`feedback`] | (2-61)..(2-69) | state feedback, closed loop f(x, τ^new), equilibrium torques |
//! | [`mod@linearize`] | (2-70)..(2-79) | central-difference A, B at an equilibrium |
//! | [`transfer`] | (2-80)..(2-102) | per-axis joint and Cartesian transfer functions |
//! | [`nonlinear`] | (2-45), (2-61)..(2-69), (2-16) | [`PhantomNonlinear`], a [`crate::plant::Device`] |
//!
//! The thesis has several typos in chapter 2. In each case the reading used is the
//! one that reproduces the thesis's own printed numbers. The readings are
//! documented where they are implemented, and in `docs/model-ch2.md` (thesis value,
//! our value, relative error). In short: M22 (2-47) and M33 (2-50) are re-bracketed
//! or renamed; N2 (2-58) uses l5; N3 (2-59) reads `l2 m_a + 2 l3 m_c + 2 l6 m_df`;
//! (2-65) swaps Γ and K + C; the −304.05 γ1 of (2-76) belongs in row 4. The printed
//! C32 (2-57) breaks the skew-symmetry of Ṁ − 2C, so an energy-consistent
//! alternative is offered. The Cartesian TFs (2-97)..(2-102) are tool-frame,
//! `J_ii² · θ̇_i/τ_i`.

pub mod dynamics;
pub mod feedback;
pub mod kinematics;
pub mod linearize;
pub mod nonlinear;
pub mod params;
pub mod transfer;

#[cfg(test)]
mod report;

pub use dynamics::{coriolis_matrix, forward_dynamics, gravity_torque, mass_matrix, CoriolisForm};
pub use feedback::{equilibrium_tau_new, ClosedLoop};
pub use kinematics::{
    body_jacobian, forward, hybrid_velocity, inverse, joint_torque_from_hybrid_wrench,
    KinematicsError, Pose,
};
pub use linearize::{linearize, linearize_at_rest, thesis_linearization, Linearization};
pub use nonlinear::{NonlinearConfigError, PhantomNonlinear};
pub use params::{FeedbackGains, PhantomParams, EQUILIBRIUM_RAD, MAX_FORCE_N};
pub use transfer::{derived_velocity_tf, thesis_velocity_tf};
