//! Colgate–Schenkel passivity of a sampled virtual wall (thesis §1, (1-2)..(1-7)).
//!
//! A device of mass m and physical damping b (N·s/m), sampled with period T, renders
//! the wall `H(z) = K + B (z − 1)/(T z)` (1-3) (K in N/m, B in N·s/m). The
//! necessary and sufficient passivity condition (1-2) is
//!
//! ```text
//! b > (T/2) · Re{(1 − e^{−jωT}) H(e^{jωT})} / (1 − cos ωT),   0 ≤ ω ≤ π/T
//! ```
//!
//! which for (1-3) is `b > K T/2 − B cos ωT` (1-5), maximized at `ω = π/T` for
//! `B ≥ 0` (1-6) and at `ω → 0` for `B < 0`, i.e. `b > K T/2 + |B|` (1-7).
//!
//! **Reading.** (1-2) and (1-4) as printed mix `cos(ω)` with `e^{−jωT}` and
//! `ω_N = π/T`; we read `ω` in rad/s throughout, i.e. `cos(ωT)`, as (1-5) does.
//! (1-5)'s `B` is (1-3)'s `b_e`.
//!
//! The Colgate–Schenkel model is a one-port (device plus wall); chapter 3's model is
//! the two-port (3-14) with a delay and a second device. They agree in one place:
//! at `Ke = 0` the two-port's `ω → 0⁺` limit is `|be| ≤ b + kT/2`
//! ([`super::low_frequency`]) against Colgate's `|B| < b`.

use super::PassivityError;
use nalgebra::Complex;
use serde::{Deserialize, Serialize};

fn finite(name: &str, v: f64) -> Result<f64, PassivityError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(PassivityError::BadArgument(format!("{name} = {v}")))
    }
}

fn period(t: f64) -> Result<f64, PassivityError> {
    if t.is_finite() && t > 0.0 {
        Ok(t)
    } else {
        Err(PassivityError::BadPeriod(t))
    }
}

/// The smallest device damping (N·s/m) the bound (1-7) requires: `K T/2 + |B|`
/// (K N/m, B N·s/m, T s); the damping must exceed it strictly.
pub fn min_device_damping(
    k_n_per_m: f64,
    b_n_s_per_m: f64,
    period_s: f64,
) -> Result<f64, PassivityError> {
    Ok(finite("K", k_n_per_m)? * period(period_s)? / 2.0 + finite("B", b_n_s_per_m)?.abs())
}

/// True when a device with damping `device_b` (N·s/m) renders the wall (K, B)
/// passively at period T (s): `b > K T/2 + |B|` (1-6), (1-7).
pub fn is_passive(
    device_b_n_s_per_m: f64,
    k_n_per_m: f64,
    b_n_s_per_m: f64,
    period_s: f64,
) -> Result<bool, PassivityError> {
    Ok(finite("b", device_b_n_s_per_m)? > min_device_damping(k_n_per_m, b_n_s_per_m, period_s)?)
}

/// The supremum of wall stiffness (N/m) for a device damping b and wall damping B:
/// `2 (b − |B|)/T` (not attained; ≤ 0 means no passive stiffness).
pub fn max_stiffness(
    device_b_n_s_per_m: f64,
    b_n_s_per_m: f64,
    period_s: f64,
) -> Result<f64, PassivityError> {
    Ok(
        2.0 * (finite("b", device_b_n_s_per_m)? - finite("B", b_n_s_per_m)?.abs())
            / period(period_s)?,
    )
}

/// The supremum of `|B|` (N·s/m) for a device damping b and wall stiffness K:
/// `b − K T/2` (not attained; ≤ 0 means none).
pub fn max_wall_damping(
    device_b_n_s_per_m: f64,
    k_n_per_m: f64,
    period_s: f64,
) -> Result<f64, PassivityError> {
    Ok(finite("b", device_b_n_s_per_m)? - finite("K", k_n_per_m)? * period(period_s)? / 2.0)
}

/// The right-hand side of (1-2) for the wall (1-3) at `ω` (rad/s), evaluated from the
/// complex expression: `(T/2) Re{(1 − e^{−jωT}) H(e^{jωT})}/(1 − cos ωT)`, N·s/m.
/// `ω = 0` (0/0) is an error; use [`rhs_1_5`] there.
pub fn rhs_1_2(
    k_n_per_m: f64,
    b_n_s_per_m: f64,
    period_s: f64,
    omega_rad_per_s: f64,
) -> Result<f64, PassivityError> {
    let t = period(period_s)?;
    let (k, b) = (finite("K", k_n_per_m)?, finite("B", b_n_s_per_m)?);
    let wt = finite("ω", omega_rad_per_s)? * t;
    let den = 1.0 - wt.cos();
    if den == 0.0 {
        return Err(PassivityError::BadArgument(
            "(1-2) is 0/0 at ωT = 0 mod 2π".into(),
        ));
    }
    let z = Complex::new(wt.cos(), wt.sin());
    let h = (z - 1.0) / (z * t) * b + k;
    let lead = Complex::new(1.0, 0.0) - z.inv();
    Ok(t / 2.0 * (lead * h).re / den)
}

/// (1-5): `K T/2 − B cos ωT` (N·s/m) at `ω` in rad/s.
pub fn rhs_1_5(
    k_n_per_m: f64,
    b_n_s_per_m: f64,
    period_s: f64,
    omega_rad_per_s: f64,
) -> Result<f64, PassivityError> {
    let t = period(period_s)?;
    Ok(finite("K", k_n_per_m)? * t / 2.0
        - finite("B", b_n_s_per_m)? * (finite("ω", omega_rad_per_s)? * t).cos())
}

/// The Colgate–Schenkel limits for one device damping, for reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ColgateLimits {
    /// Device damping b, N·s/m.
    pub device_damping_n_s_per_m: f64,
    /// Sample period T, s.
    pub period_s: f64,
    /// Supremum of K at B = 0: `2b/T`, N/m.
    pub max_stiffness_at_b0_n_per_m: f64,
    /// Supremum of |B| at K = 0: `b`, N·s/m.
    pub max_damping_at_k0_n_s_per_m: f64,
}

/// [`ColgateLimits`] for a device damping (N·s/m) and period (s).
pub fn limits(device_b_n_s_per_m: f64, period_s: f64) -> Result<ColgateLimits, PassivityError> {
    Ok(ColgateLimits {
        device_damping_n_s_per_m: device_b_n_s_per_m,
        period_s,
        max_stiffness_at_b0_n_per_m: max_stiffness(device_b_n_s_per_m, 0.0, period_s)?,
        max_damping_at_k0_n_s_per_m: max_wall_damping(device_b_n_s_per_m, 0.0, period_s)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    #[test]
    fn bound_1_6_and_1_7() {
        assert_eq!(min_device_damping(1000.0, 5.0, 0.01).unwrap(), 10.0);
        assert_eq!(min_device_damping(1000.0, -5.0, 0.01).unwrap(), 10.0);
        assert!(is_passive(10.1, 1000.0, 5.0, 0.01).unwrap());
        assert!(!is_passive(10.0, 1000.0, 5.0, 0.01).unwrap());
        assert_eq!(max_stiffness(10.0, 5.0, 0.01).unwrap(), 1000.0);
        assert_eq!(max_wall_damping(10.0, 1000.0, 0.01).unwrap(), 5.0);
        let l = limits(304.0 / 22.53, 0.01).unwrap();
        assert!((l.max_stiffness_at_b0_n_per_m - 2698.62).abs() < 0.01);
        assert!(min_device_damping(f64::NAN, 0.0, 0.01).is_err());
        assert!(min_device_damping(1.0, 0.0, 0.0).is_err());
        assert!(rhs_1_2(1.0, 1.0, 0.01, 0.0).is_err());
    }

    proptest! {
        /// (1-2) evaluated from the complex expression equals (1-5), and its maximum
        /// over (0, π/T] is (1-7).
        #[test]
        fn complex_form_reduces_to_1_5_and_1_7(
            k in 0.0f64..5000.0, b in -50.0f64..50.0, t in 1e-4f64..0.05,
        ) {
            let mut max: f64 = f64::NEG_INFINITY;
            for i in 1..=400 {
                let w = i as f64 / 400.0 * PI / t;
                let a = rhs_1_2(k, b, t, w).unwrap();
                let c = rhs_1_5(k, b, t, w).unwrap();
                prop_assert!((a - c).abs() <= 1e-9 * (1.0 + c.abs()), "{} vs {}", a, c);
                max = max.max(a);
            }
            // the sup over (0, π/T] is approached at ω → 0 when B < 0
            let sup = rhs_1_5(k, b, t, 0.0).unwrap().max(max);
            let bound = min_device_damping(k, b, t).unwrap();
            prop_assert!((sup - bound).abs() <= 1e-9 * (1.0 + bound));
        }
    }
}
