//! The immittance matrix (3-14) of the networked haptic display at `z = e^{jω}`:
//!
//! ```text
//! [V_h1]   [ HD1                          −z⁻ᵈ·HD2·VC1·ZOH·HD1 ] [F_e1]
//! [V_h2] = [ −z⁻ᵈ·HD1·VC2·ZOH·HD2         HD2                  ] [F_e2]
//! ```
//!
//! **Readings.**
//! * (3-14) writes `VE1`, `VE2` in the off-diagonal terms; §3.6 item (4) says the
//!   computation uses the virtual couplings (3-42), so `VE_i` is read as the
//!   coupling `VC_i(z) = be + Ke·T·z/(z − 1)` (3-26), (3-29), (3-42).
//! * The printed `z⁻¹` is the unit delay `DELAY(z) = zⁿ`, `n = −1` (3-32)..(3-34);
//!   here `n = −d` with `d` = [`TwoPortOptions::delay_ticks`].
//! * `ZOH` is the normalized hold `(z + 1)/(2 z)` (3-23); [`HoldModel::Unity`] drops
//!   it (for use with an exact-ZOH device, which already contains its hold).
//! * The thesis calls the matrix `G` (alternate hybrid, (3-5)), but it maps efforts
//!   `(F_e1, F_e2)` to flows `(V_h1, V_h2)`: it is an admittance matrix in the sense
//!   of (3-3). Llewellyn's criteria hold in any immittance form, and so do the
//!   passivity conditions on `G + Gᴴ`, so only the naming differs.
//! * The off-diagonal entries share one factor `A = −z⁻ᵈ·HD1·HD2·ZOH` (products
//!   commute): `g12 = A·VC1`, `g21 = A·VC2`. With equal couplings (§3.6 item (2)),
//!   `g12 = g21`; then `Re(g12 g21) + |g12 g21| = 2 (Re g12)²` and
//!   `|g12 + g21*|²/4 = (Re g12)²`, so (3-13) is exactly twice (3-37) and passivity
//!   and unconditional stability coincide.
//!
//! [`ImmittanceSample`] holds `g11`, `g22`, `A` and `A·c` with `c = T z/(z − 1)`, so
//! that `g12 = be1·A + Ke1·(A·c)` for any coupling without re-evaluating the TFs.

use super::admittance::{z_at, DiscreteAdmittance, HdDiscretization, ZFactored};
use super::grid::FrequencyGrid;
use super::PassivityError;
use crate::lti::Tf;
use crate::netloop::Coupling;
use crate::plant::{Axis, PlantSpec};
use nalgebra::Complex;
use serde::{Deserialize, Serialize};

/// The hold in the off-diagonal terms of (3-14).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum HoldModel {
    /// `ZOH(z) = (z + 1)/(2 z)` (3-23): the hold with the sampler's `1/T` folded in.
    #[default]
    Normalized,
    /// No hold factor (1).
    Unity,
}

/// Everything except the devices and the coupling: the thesis's defaults are
/// [`TwoPortOptions::THESIS`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwoPortOptions {
    /// Sample period T in s (thesis: 0.01 s, §3.5.6).
    pub period_s: f64,
    /// Delay d in ticks: `DELAY(z) = z⁻ᵈ` (3-32) (thesis: d = 1, n = −1).
    pub delay_ticks: u32,
    /// How the device TFs are discretized (thesis: backward rectangular).
    pub hd: HdDiscretization,
    /// The hold in the off-diagonal terms (thesis: (3-23)).
    pub hold: HoldModel,
}

impl TwoPortOptions {
    /// T = 0.01 s, d = 1, backward rectangular devices, hold (3-23).
    pub const THESIS: TwoPortOptions = TwoPortOptions {
        period_s: 0.01,
        delay_ticks: 1,
        hd: HdDiscretization::BackwardRectangular,
        hold: HoldModel::Normalized,
    };

    /// The thesis's options with another period T (s).
    pub fn with_period(period_s: f64) -> TwoPortOptions {
        TwoPortOptions {
            period_s,
            ..TwoPortOptions::THESIS
        }
    }
}

impl Default for TwoPortOptions {
    fn default() -> Self {
        TwoPortOptions::THESIS
    }
}

/// The four entries of (3-14) at one frequency, in (m/s)/N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImmittanceMatrix {
    /// `g11 = HD1`.
    pub g11: Complex<f64>,
    /// `g12 = −z⁻ᵈ HD2 VC1 ZOH HD1`.
    pub g12: Complex<f64>,
    /// `g21 = −z⁻ᵈ HD1 VC2 ZOH HD2`.
    pub g21: Complex<f64>,
    /// `g22 = HD2`.
    pub g22: Complex<f64>,
}

/// The coupling-independent parts of (3-14) at one frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImmittanceSample {
    /// ω in rad/sample.
    pub omega_rad_per_sample: f64,
    /// `g11 = HD1(e^{jω})`, (m/s)/N.
    pub g11: Complex<f64>,
    /// `g22 = HD2(e^{jω})`, (m/s)/N.
    pub g22: Complex<f64>,
    /// `A = −z⁻ᵈ HD1 HD2 ZOH`, (m/s)²/N²; `g12 = A·VC1`.
    pub a: Complex<f64>,
    /// `A·c` with `c = T z/(z − 1)` (s), so `g12 = be1·A + Ke1·(A·c)`.
    pub ac: Complex<f64>,
}

impl ImmittanceSample {
    /// The matrix for couplings `c1` (in `g12`) and `c2` (in `g21`).
    pub fn matrix(&self, c1: Coupling, c2: Coupling) -> ImmittanceMatrix {
        ImmittanceMatrix {
            g11: self.g11,
            g12: self.a * c1.be + self.ac * c1.ke,
            g21: self.a * c2.be + self.ac * c2.ke,
            g22: self.g22,
        }
    }
}

/// The virtual coupling impedance (3-42) `VC(e^{jω}) = be + Ke·T·e^{jω}/(e^{jω} − 1)`
/// in N·s/m. Its real part is `be + Ke·T/2` (3-43); its imaginary part is
/// `−(Ke·T/2)·sin ω/(1 − cos ω)` — the printed (3-44) (and (3-28), (3-31)) has the
/// sign flipped (see [`super::benchmark`]). Singular at `ω = 0` when `Ke ≠ 0`.
pub fn coupling_impedance(
    omega_rad_per_sample: f64,
    coupling: Coupling,
    period_s: f64,
) -> Result<Complex<f64>, PassivityError> {
    let z = z_at(omega_rad_per_sample);
    let c = ZFactored {
        zm1_power: -1,
        rest: z * period_s,
    };
    if coupling.ke == 0.0 {
        return Ok(Complex::new(coupling.be, 0.0));
    }
    Ok(c.value(omega_rad_per_sample)? * coupling.ke + coupling.be)
}

/// The two-port of Figure 3-4: two devices, the hold, the delay. The couplings are
/// supplied per evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoPort {
    hd1: DiscreteAdmittance,
    hd2: DiscreteAdmittance,
    options: TwoPortOptions,
}

impl TwoPort {
    /// Devices `hd1`, `hd2` (continuous velocity/force TFs in `s`, (m/s)/N).
    pub fn new(hd1: &Tf, hd2: &Tf, options: TwoPortOptions) -> Result<Self, PassivityError> {
        Ok(TwoPort {
            hd1: DiscreteAdmittance::new(hd1, options.hd, options.period_s)?,
            hd2: DiscreteAdmittance::new(hd2, options.hd, options.period_s)?,
            options,
        })
    }

    /// Two identical devices (§3.6 item (2)).
    pub fn symmetric(hd: &Tf, options: TwoPortOptions) -> Result<Self, PassivityError> {
        TwoPort::new(hd, hd, options)
    }

    /// Two identical devices given by a plant name on one axis
    /// ([`PlantSpec::velocity_tf_on`]). The nonlinear plant uses `derived-<axis>`.
    pub fn from_plant(
        plant: &PlantSpec,
        axis: Axis,
        options: TwoPortOptions,
    ) -> Result<Self, PassivityError> {
        TwoPort::symmetric(&plant.velocity_tf_on(axis), options)
    }

    /// Device 1.
    pub fn hd1(&self) -> &DiscreteAdmittance {
        &self.hd1
    }

    /// Device 2.
    pub fn hd2(&self) -> &DiscreteAdmittance {
        &self.hd2
    }

    /// The options this was built with.
    pub fn options(&self) -> &TwoPortOptions {
        &self.options
    }

    /// The coupling-independent parts at `ω` (rad/sample).
    pub fn sample(&self, omega_rad_per_sample: f64) -> Result<ImmittanceSample, PassivityError> {
        let w = omega_rad_per_sample;
        if !w.is_finite() {
            return Err(PassivityError::BadArgument(format!("ω = {w}")));
        }
        let z = z_at(w);
        let h1 = self.hd1.eval(w);
        let h2 = self.hd2.eval(w);
        let delay = z.powi(-(self.options.delay_ticks as i32));
        let hold = match self.options.hold {
            HoldModel::Normalized => (z + 1.0) / (z * 2.0),
            HoldModel::Unity => Complex::new(1.0, 0.0),
        };
        let a = h1 * h2 * ZFactored::constant(-delay * hold);
        let ac = a * ZFactored {
            zm1_power: -1,
            rest: z * self.options.period_s,
        };
        Ok(ImmittanceSample {
            omega_rad_per_sample: w,
            g11: h1.value(w)?,
            g22: h2.value(w)?,
            a: a.value(w)?,
            ac: ac.value(w)?,
        })
    }

    /// The samples at every frequency of `grid`.
    pub fn samples(&self, grid: &FrequencyGrid) -> Result<Vec<ImmittanceSample>, PassivityError> {
        grid.omega_rad_per_sample
            .iter()
            .map(|&w| self.sample(w))
            .collect()
    }

    /// The full matrix at `ω` (rad/sample) for couplings `c1` (user 1) and `c2`.
    pub fn matrix(
        &self,
        omega_rad_per_sample: f64,
        c1: Coupling,
        c2: Coupling,
    ) -> Result<ImmittanceMatrix, PassivityError> {
        Ok(self.sample(omega_rad_per_sample)?.matrix(c1, c2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::c2d_backward;
    use std::f64::consts::PI;

    fn hx() -> Tf {
        Tf::s(&[22.53, 0.0], &[1.0, 304.0, 304.0])
    }

    /// (3-14) computed the plain way: TFs in z multiplied as complex numbers.
    fn direct(w: f64, c1: Coupling, c2: Coupling) -> ImmittanceMatrix {
        let t = 0.01;
        let hd = c2d_backward(&hx(), t);
        let z = Complex::new(w.cos(), w.sin());
        let h = hd.eval(z);
        let vc = |c: Coupling| c.be + z * (c.ke * t) / (z - 1.0);
        let zoh = (z + 1.0) / (z * 2.0);
        ImmittanceMatrix {
            g11: h,
            g12: -(h * vc(c1) * zoh * h) / z,
            g21: -(h * vc(c2) * zoh * h) / z,
            g22: h,
        }
    }

    #[test]
    fn matches_the_direct_product_of_3_14() {
        let tp = TwoPort::symmetric(&hx(), TwoPortOptions::THESIS).unwrap();
        let c1 = Coupling { ke: 400.0, be: 7.0 };
        let c2 = Coupling { ke: 30.0, be: 2.0 };
        for w in [0.01, 0.1 * PI, 1.0, 2.5, PI] {
            let a = tp.matrix(w, c1, c2).unwrap();
            let b = direct(w, c1, c2);
            for (x, y) in [
                (a.g11, b.g11),
                (a.g12, b.g12),
                (a.g21, b.g21),
                (a.g22, b.g22),
            ] {
                assert!(
                    (x - y).norm() <= 1e-12 * y.norm().max(1e-15),
                    "w={w}: {x} {y}"
                );
            }
        }
    }

    #[test]
    fn omega_zero_is_finite_for_the_phantom_and_singular_for_first_order() {
        let tp = TwoPort::symmetric(&hx(), TwoPortOptions::THESIS).unwrap();
        let s = tp.sample(0.0).unwrap();
        assert_eq!(s.a, Complex::new(0.0, 0.0));
        assert_eq!(s.ac, Complex::new(0.0, 0.0));
        let s = tp.sample(2.0 * PI).unwrap();
        assert_eq!(s.ac, Complex::new(0.0, 0.0));
        let fo = TwoPort::symmetric(&Tf::s(&[1.0], &[1.0, 1.0]), TwoPortOptions::THESIS).unwrap();
        assert!(matches!(
            fo.sample(0.0),
            Err(PassivityError::Singular { .. })
        ));
        assert!(fo.sample(0.3).is_ok());
        assert!(tp.sample(f64::NAN).is_err());
    }

    #[test]
    fn coupling_real_part_is_3_43_and_imaginary_part_is_negative() {
        let c = Coupling { ke: 500.0, be: 3.0 };
        for w in [0.2, 1.0, 3.0] {
            let v = coupling_impedance(w, c, 0.01).unwrap();
            assert!((v.re - (3.0 + 0.5 * 500.0 * 0.01)).abs() < 1e-12);
            let im = -0.5 * 500.0 * 0.01 * w.sin() / (1.0 - w.cos());
            assert!((v.im - im).abs() < 1e-12, "{v}");
        }
        assert!(coupling_impedance(0.0, c, 0.01).is_err());
        let v = coupling_impedance(0.0, Coupling { ke: 0.0, be: 3.0 }, 0.01).unwrap();
        assert_eq!(v, Complex::new(3.0, 0.0));
    }

    #[test]
    fn delay_and_hold_options_enter_a() {
        let base = TwoPort::symmetric(&hx(), TwoPortOptions::THESIS).unwrap();
        let d2 = TwoPort::symmetric(
            &hx(),
            TwoPortOptions {
                delay_ticks: 2,
                ..TwoPortOptions::THESIS
            },
        )
        .unwrap();
        let unity = TwoPort::symmetric(
            &hx(),
            TwoPortOptions {
                hold: HoldModel::Unity,
                ..TwoPortOptions::THESIS
            },
        )
        .unwrap();
        let w = 0.7;
        let z = z_at(w);
        let a = base.sample(w).unwrap().a;
        assert!((d2.sample(w).unwrap().a - a / z).norm() < 1e-15);
        let zoh = (z + 1.0) / (z * 2.0);
        assert!((unity.sample(w).unwrap().a - a / zoh).norm() < 1e-14);
    }
}
