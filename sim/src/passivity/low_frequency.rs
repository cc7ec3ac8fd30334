//! The analytic `ω → 0⁺` limit of the per-frequency constraint, for identical
//! devices discretized backward-rectangular (the thesis's setting).
//!
//! Write the device as `HD(s) = s·P(s)` with `P(s) = p0 + p1 s + O(s²)` (for a
//! mass–damper–spring admittance `s/(m s² + b s + k)`: `p0 = 1/k`, `p1 = −b/k²`).
//! With `Ω = ω/T` (rad/s), backward rectangular gives `s = (1 − e^{−jω})/T =
//! jΩ + TΩ²/2 + O(Ω³)`, and to leading order
//!
//! ```text
//! Re HD          = Ω² (p0 T/2 − p1)
//! A = −z⁻ᵈ HD² H = p0² Ω² (1 + jκΩ),   κ = 2 p1/p0 − T(1 + d − h1)
//! VC = be + Ke/s = be + Ke T/2 − j Ke/Ω
//! Re(A·VC)       = p0² Ω² (be + Ke (T/2 + κ))
//! ```
//!
//! where `H(e^{jω}) = 1 + j h1 ω + …` is the hold (`h1 = −1/2` for (3-23), 0 for
//! none). Both sides of `|Re(A·VC)| ≤ Re HD` are `O(Ω²)`, so the constraint tends to a
//! fixed slab:
//!
//! ```text
//! |be − λ Ke| ≤ μ,   λ = −2 p1/p0 + T(1/2 + d − h1),   μ = (p0 T/2 − p1)/p0²
//! ```
//!
//! i.e. `λ = 2b/k + T(1 + d)`, `μ = b + kT/2` for a mass–damper–spring with the hold
//! (3-23). At `Ke = 0` this is `|be| ≤ b + kT/2`: the device's own damping bounds the
//! coupling damping, as in Colgate–Schenkel's `|B| < b` (1-7). The thesis's grid never
//! sees this constraint (its lowest non-zero frequency is 0.314 rad/sample).

use super::admittance::HdDiscretization;
use super::immittance::{HoldModel, TwoPortOptions};
use super::PassivityError;
use crate::lti::{Domain, Tf};
use serde::{Deserialize, Serialize};

/// The limit slab `|be − λ·Ke| ≤ μ` (see module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LowFrequencySlab {
    /// `p0 = P(0)`, m/N (`1/k`).
    pub p0_m_per_n: f64,
    /// `p1 = P'(0)`, m·s/N (`−b/k²`).
    pub p1_m_s_per_n: f64,
    /// Effective device stiffness `k = 1/p0`, N/m.
    pub stiffness_n_per_m: f64,
    /// Effective device damping `b = −p1/p0²`, N·s/m (the low-frequency resistance
    /// `Re(1/HD(jΩ))`, `Ω → 0`).
    pub damping_n_s_per_m: f64,
    /// `λ`, s.
    pub lambda_s: f64,
    /// `μ`, N·s/m.
    pub mu_n_s_per_m: f64,
}

impl LowFrequencySlab {
    /// The slab in the `|α be + β Ke| ≤ 1` form of [`super::region::Slab`]: `α = 1/μ`.
    pub fn alpha(&self) -> f64 {
        1.0 / self.mu_n_s_per_m
    }

    /// `β = −λ/μ`.
    pub fn beta(&self) -> f64 {
        -self.lambda_s / self.mu_n_s_per_m
    }

    /// True when `(Ke N/m, be N·s/m)` satisfies the limit constraint.
    pub fn contains(&self, ke: f64, be: f64) -> bool {
        (be - self.lambda_s * ke).abs() <= self.mu_n_s_per_m
    }
}

/// The `ω → 0⁺` slab for two identical devices `plant` (continuous velocity/force TF
/// with exactly one zero at `s = 0` and no pole there) under `options`, which must
/// use backward-rectangular devices.
pub fn low_frequency_slab(
    plant: &Tf,
    options: &TwoPortOptions,
) -> Result<LowFrequencySlab, PassivityError> {
    let t = options.period_s;
    if !(t.is_finite() && t > 0.0) {
        return Err(PassivityError::BadPeriod(t));
    }
    if options.hd != HdDiscretization::BackwardRectangular {
        return Err(PassivityError::NotApplicable(
            "the low-frequency limit is derived for backward-rectangular devices".into(),
        ));
    }
    if plant.domain != Domain::S {
        return Err(PassivityError::BadPlant(
            "the device TF must be in s".into(),
        ));
    }
    let n = plant.num.coeffs();
    let d = plant.den.coeffs();
    if n.len() < 2 || n[0] != 0.0 || n[1] == 0.0 || d[0] == 0.0 {
        return Err(PassivityError::NotApplicable(
            "the device TF must be s·P(s) with P(0) finite and non-zero".into(),
        ));
    }
    let (np0, np1) = (n[1], n.get(2).copied().unwrap_or(0.0));
    let (d0, d1) = (d[0], d.get(1).copied().unwrap_or(0.0));
    let p0 = np0 / d0;
    let p1 = (np1 * d0 - np0 * d1) / (d0 * d0);
    if !(p0.is_finite() && p1.is_finite()) {
        return Err(PassivityError::BadPlant("non-finite coefficients".into()));
    }
    let h1 = match options.hold {
        HoldModel::Normalized => -0.5,
        HoldModel::Unity => 0.0,
    };
    let dly = options.delay_ticks as f64;
    Ok(LowFrequencySlab {
        p0_m_per_n: p0,
        p1_m_s_per_n: p1,
        stiffness_n_per_m: 1.0 / p0,
        damping_n_s_per_m: -p1 / (p0 * p0),
        lambda_s: -2.0 * p1 / p0 + t * (0.5 + dly - h1),
        mu_n_s_per_m: (p0 * t / 2.0 - p1) / (p0 * p0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passivity::immittance::TwoPort;
    use crate::passivity::region::Slabs;
    use crate::plant::{Axis, PlantSpec};

    #[test]
    fn x_axis_limit_is_b_plus_kt_over_2() {
        let hx = PlantSpec::Thesis(Axis::X).velocity_tf(Axis::X);
        let s = low_frequency_slab(&hx, &TwoPortOptions::THESIS).unwrap();
        let (b, k) = (304.0 / 22.53, 304.0 / 22.53);
        assert!((s.damping_n_s_per_m - b).abs() < 1e-12);
        assert!((s.stiffness_n_per_m - k).abs() < 1e-12);
        assert!((s.mu_n_s_per_m - (b + k * 0.01 / 2.0)).abs() < 1e-12);
        assert!((s.lambda_s - (2.0 * b / k + 0.01 * 2.0)).abs() < 1e-12);
    }

    #[test]
    fn limit_matches_the_lowest_fine_grid_samples() {
        for axis in Axis::ALL {
            for options in [
                TwoPortOptions::THESIS,
                TwoPortOptions {
                    delay_ticks: 3,
                    hold: HoldModel::Unity,
                    ..TwoPortOptions::with_period(0.001)
                },
            ] {
                let plant = PlantSpec::Thesis(axis).velocity_tf(axis);
                let lim = low_frequency_slab(&plant, &options).unwrap();
                let tp = TwoPort::symmetric(&plant, options).unwrap();
                let w = 1e-6;
                let sl = Slabs::from_samples("one", &[tp.sample(w).unwrap()]);
                let s = sl.slabs[0];
                let rel = |a: f64, b: f64| ((a - b) / b).abs();
                assert!(
                    rel(s.alpha, lim.alpha()) < 1e-4,
                    "{axis:?} α {} {}",
                    s.alpha,
                    lim.alpha()
                );
                assert!(
                    rel(s.beta, lim.beta()) < 1e-4,
                    "{axis:?} β {} {}",
                    s.beta,
                    lim.beta()
                );
            }
        }
    }

    #[test]
    fn inapplicable_cases_are_errors() {
        let fo = Tf::s(&[1.0], &[1.0, 1.0]);
        assert!(low_frequency_slab(&fo, &TwoPortOptions::THESIS).is_err());
        let hx = Tf::s(&[22.53, 0.0], &[1.0, 304.0, 304.0]);
        let zoh = TwoPortOptions {
            hd: HdDiscretization::Zoh,
            ..TwoPortOptions::THESIS
        };
        assert!(low_frequency_slab(&hx, &zoh).is_err());
        assert!(low_frequency_slab(&hx, &TwoPortOptions::with_period(-1.0)).is_err());
    }
}
