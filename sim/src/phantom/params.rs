//! Physical parameters of the PHANToM Premium 1.5, equations (2-19)..(2-44), the
//! state-feedback gains of §2.3.1 and the operating point of §2.3.5.
//!
//! All values are SI (m, kg, kg·m², m/s²). The thesis prints the two centre-of-mass
//! offsets `l5` (2-37) and `l6` (2-43) in millimetres (−36.8 and −52.7); they are
//! converted here to −0.0368 m and −0.0527 m. Every other value is printed in SI
//! already ("MKS unless otherwise noted", §2.2.4).

use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_4;

/// Gravitational acceleration used by default, 9.81 m/s² (gravity along −y, §2.2.5).
pub const G_M_S2: f64 = 9.81;

/// Standard gravity, 9.80665 m/s².
///
/// Not the default. With this value the gravity entries of the thesis, a52 = −4.748
/// and a63 = 55.945 in (2-76), come out to about 1e-5 relative error. With 9.81 m/s²
/// the error is about 3.5e-4 (see `docs/model-ch2.md`). So the thesis most likely used
/// standard gravity.
pub const G_STANDARD_M_S2: f64 = 9.80665;

/// Maximum force the device can exert, 8.5 N (Appendix A, "Maximum exertable force").
pub const MAX_FORCE_N: f64 = 8.5;

/// Continuous force the device can exert (24 h), 1.4 N (Appendix A).
pub const CONTINUOUS_FORCE_N: f64 = 1.4;

/// Operating point of §2.3.5: joint angles `(θ1, θ2, θ3) = (0, π/4, π/4)` in rad.
pub const EQUILIBRIUM_RAD: [f64; 3] = [0.0, FRAC_PI_4, FRAC_PI_4];

/// Link lengths, masses and inertias of the PHANToM Premium 1.5, (2-19)..(2-44).
///
/// The inertias are the diagonal entries of the segment inertia matrices (2-23),
/// (2-28), (2-33), (2-39); the motor inertia is already included in the x-axis
/// inertias (transmission ratio 11.6:1, §2.2.4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhantomParams {
    /// l1 = 0.215 m (2-19): length of the upper link (axis 2 to the elbow).
    pub l1_m: f64,
    /// l2 = 0.170 m (2-20): length of the lower link (elbow to the tip).
    pub l2_m: f64,
    /// l3 = 0.0325 m (2-21): offset of segment C's centre of mass.
    pub l3_m: f64,
    /// l5 = −0.0368 m (2-37, printed −36.8 mm): centre of mass of segment BE.
    pub l5_m: f64,
    /// l6 = −0.0527 m (2-43, printed −52.7 mm): centre of mass of segment DF.
    pub l6_m: f64,
    /// m_a = 0.0202 kg (2-22): mass of segment A.
    pub m_a_kg: f64,
    /// I_axx = 0.4864e-4 kg·m² (2-24).
    pub i_axx_kg_m2: f64,
    /// I_ayy = 0.001843e-4 kg·m² (2-25).
    pub i_ayy_kg_m2: f64,
    /// I_azz = 0.4864e-4 kg·m² (2-26).
    pub i_azz_kg_m2: f64,
    /// m_c = 0.0249 kg (2-27): mass of segment C.
    pub m_c_kg: f64,
    /// I_cxx = 0.959e-4 kg·m² (2-29).
    pub i_cxx_kg_m2: f64,
    /// I_cyy = 0.959e-4 kg·m² (2-30).
    pub i_cyy_kg_m2: f64,
    /// I_czz = 0.0051e-4 kg·m² (2-31).
    pub i_czz_kg_m2: f64,
    /// m_be = 0.2359 kg (2-32): mass of segment BE.
    pub m_be_kg: f64,
    /// I_bexx = 11.09e-4 kg·m² (2-34).
    pub i_bexx_kg_m2: f64,
    /// I_beyy = 10.06e-4 kg·m² (2-35).
    pub i_beyy_kg_m2: f64,
    /// I_bezz = 0.591e-4 kg·m² (2-36).
    pub i_bezz_kg_m2: f64,
    /// m_df = 0.1906 kg (2-38): mass of segment DF.
    pub m_df_kg: f64,
    /// I_dfxx = 7.11e-4 kg·m² (2-40).
    pub i_dfxx_kg_m2: f64,
    /// I_dfyy = 0.629e-4 kg·m² (2-41).
    pub i_dfyy_kg_m2: f64,
    /// I_dfzz = 6.246e-4 kg·m² (2-42).
    pub i_dfzz_kg_m2: f64,
    /// I_baseyy = 11.87e-4 kg·m² (2-44): inertia of the base about the vertical axis.
    pub i_baseyy_kg_m2: f64,
    /// Gravitational acceleration in m/s² (gravity along −y). Default [`G_M_S2`].
    pub g_m_s2: f64,
}

impl PhantomParams {
    /// The values printed in the thesis, (2-19)..(2-44), in SI, with g = 9.81 m/s².
    pub const THESIS: PhantomParams = PhantomParams {
        l1_m: 0.215,
        l2_m: 0.170,
        l3_m: 0.0325,
        l5_m: -36.8e-3,
        l6_m: -52.7e-3,
        m_a_kg: 0.0202,
        i_axx_kg_m2: 0.4864e-4,
        i_ayy_kg_m2: 0.001843e-4,
        i_azz_kg_m2: 0.4864e-4,
        m_c_kg: 0.0249,
        i_cxx_kg_m2: 0.959e-4,
        i_cyy_kg_m2: 0.959e-4,
        i_czz_kg_m2: 0.0051e-4,
        m_be_kg: 0.2359,
        i_bexx_kg_m2: 11.09e-4,
        i_beyy_kg_m2: 10.06e-4,
        i_bezz_kg_m2: 0.591e-4,
        m_df_kg: 0.1906,
        i_dfxx_kg_m2: 7.11e-4,
        i_dfyy_kg_m2: 0.629e-4,
        i_dfzz_kg_m2: 6.246e-4,
        i_baseyy_kg_m2: 11.87e-4,
        g_m_s2: G_M_S2,
    };

    /// Same as [`PhantomParams::THESIS`].
    pub fn thesis() -> PhantomParams {
        PhantomParams::THESIS
    }

    /// The same parameters with another gravitational acceleration (m/s²).
    pub fn with_gravity(self, g_m_s2: f64) -> PhantomParams {
        PhantomParams { g_m_s2, ..self }
    }

    /// The recurring product `l1·(l2·m_a + l3·m_c)` in kg·m², which appears in M11,
    /// M23, C and (2-46)..(2-57).
    pub fn coupling_kg_m2(&self) -> f64 {
        self.l1_m * (self.l2_m * self.m_a_kg + self.l3_m * self.m_c_kg)
    }
}

impl Default for PhantomParams {
    fn default() -> Self {
        PhantomParams::THESIS
    }
}

/// State-feedback gains of (2-61)..(2-63): `τ_i^new = τ_i + k_i θ̇_i + γ_i θ_i`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FeedbackGains {
    /// Velocity gains k1, k2, k3 in N·m·s/rad.
    pub k_nms_per_rad: [f64; 3],
    /// Angle gains γ1, γ2, γ3 in N·m/rad.
    pub gamma_nm_per_rad: [f64; 3],
}

impl FeedbackGains {
    /// The values the thesis picks (§2.3.6): every k and γ equal to 1.
    pub const THESIS: FeedbackGains = FeedbackGains {
        k_nms_per_rad: [1.0; 3],
        gamma_nm_per_rad: [1.0; 3],
    };
}

impl Default for FeedbackGains {
    fn default() -> Self {
        FeedbackGains::THESIS
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn millimetre_offsets_are_converted() {
        let p = PhantomParams::THESIS;
        assert_eq!(p.l5_m, -0.0368);
        assert_eq!(p.l6_m, -0.0527);
        assert_eq!(p.g_m_s2, 9.81);
        assert_eq!(p.with_gravity(G_STANDARD_M_S2).g_m_s2, 9.80665);
        assert_eq!(PhantomParams::default(), p);
        assert_eq!(FeedbackGains::default(), FeedbackGains::THESIS);
    }
}
