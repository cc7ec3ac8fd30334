//! Designing the virtual coupling (Ke, be) for a device, a VE, T and a delay d.
//!
//! * [`margins`] — maps of the regions stable at d, stable at d + 1 and with
//!   ρ ≤ 1 − ε, and the recommended point in all three (`hapticnet design`).
//! * [`delay_margin`] — the largest delay at which a coupling is still stable
//!   (`hapticnet margin`), by an exhaustive search over the delay range.
//! * [`thesis_point`] — the thesis's own pick for a VE, to mark on the maps.
//! * [`recommend`] — the small-grid search `hapticnet run` uses for its default.

pub mod delay_margin;
pub mod margins;
pub mod thesis_point;

pub use delay_margin::{delay_margin, margin_map, DelayMargin, MarginError};
pub use margins::{design, design_work_units, evaluate, Design, PointClass, PointReport};
pub use thesis_point::thesis_pick;

use crate::lti::max_modulus;
use crate::netloop::charpoly::char_poly;
use crate::netloop::LoopConfig;
use crate::plant::Axis;
use crate::stability::{verdict, Verdict};
use serde::{Deserialize, Serialize};

/// A recommended coupling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Recommendation {
    /// Coupling spring, N/m.
    pub ke: f64,
    /// Coupling damper, N·s/m.
    pub be: f64,
    /// ρ at the design delay d.
    pub rho_d: f64,
    /// ρ at d + 1.
    pub rho_d_plus_1: f64,
}

/// The grid `hapticnet run` designs on: Ke = 0..2000 N/m in steps of 50,
/// be = 0..30 N·s/m in steps of 0.5.
pub fn main_job_grid() -> (Vec<f64>, Vec<f64>) {
    (
        (0..=40).map(|i| i as f64 * 50.0).collect(),
        (0..=60).map(|i| i as f64 * 0.5).collect(),
    )
}

/// Searches `ke_grid × be_grid` (N/m × N·s/m) for the smallest ρ at the template's
/// delay among points that are stable at d and at d + 1.
pub fn recommend(
    template: &LoopConfig,
    ke_grid: &[f64],
    be_grid: &[f64],
) -> Option<Recommendation> {
    let mut best: Option<Recommendation> = None;
    for &ke in ke_grid {
        for &be in be_grid {
            let mut c = template.clone();
            c.couplings = [crate::netloop::Coupling { ke, be }; 2];
            let p = char_poly(&c, Axis::X).ok()?;
            if verdict(p.coeffs()) != Verdict::Stable {
                continue;
            }
            let mut c1 = c.clone();
            c1.delays = [c.delays[0] + 1, c.delays[1] + 1];
            let p1 = char_poly(&c1, Axis::X).ok()?;
            if verdict(p1.coeffs()) != Verdict::Stable {
                continue;
            }
            let r = max_modulus(&p.roots());
            let r1 = max_modulus(&p1.roots());
            if best.is_none_or(|b| r < b.rho_d) {
                best = Some(Recommendation {
                    ke,
                    be,
                    rho_d: r,
                    rho_d_plus_1: r1,
                });
            }
        }
    }
    best
}
