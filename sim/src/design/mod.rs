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

/// A recommendation with the grid it was finally found on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WidenedRecommendation {
    /// The pick.
    pub pick: Recommendation,
    /// Upper ends of the grid searched last (Ke N/m, be N·s/m).
    pub grid_top: (f64, f64),
    /// How many times the grid was widened because the pick was on its top edge.
    pub widened: usize,
    /// Which upper edge still binds after the last widening ("ke", "be"), if any:
    /// a larger grid might do better.
    pub binding_edge: Option<String>,
}

/// Extends an increasing uniform grid to twice its span, same step.
fn doubled(v: &[f64]) -> Vec<f64> {
    let (n, lo) = (v.len(), v[0]);
    let step = if n > 1 { v[1] - v[0] } else { 1.0 };
    (0..(2 * n).max(2)).map(|i| lo + i as f64 * step).collect()
}

/// [`recommend`], then, while the pick is on the top edge of Ke or be, the grid is
/// doubled in that direction (same step) and searched again, at most `max_widen`
/// times; an edge that still binds is reported, not hidden.
pub fn recommend_widening(
    template: &LoopConfig,
    ke_grid: &[f64],
    be_grid: &[f64],
    max_widen: usize,
) -> Option<WidenedRecommendation> {
    let (mut ke, mut be) = (ke_grid.to_vec(), be_grid.to_vec());
    let mut widened = 0;
    loop {
        let pick = recommend(template, &ke, &be)?;
        let top_ke = ke.len() > 1 && pick.ke == ke[ke.len() - 1];
        let top_be = be.len() > 1 && pick.be == be[be.len() - 1];
        let binding = match (top_ke, top_be) {
            (false, false) => None,
            (true, false) => Some("ke"),
            (false, true) => Some("be"),
            (true, true) => Some("ke and be"),
        };
        if binding.is_none() || widened == max_widen {
            return Some(WidenedRecommendation {
                pick,
                grid_top: (ke[ke.len() - 1], be[be.len() - 1]),
                widened,
                binding_edge: binding.map(str::to_string),
            });
        }
        if top_ke {
            ke = doubled(&ke);
        }
        if top_be {
            be = doubled(&be);
        }
        widened += 1;
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::PlantSpec;

    fn run_template() -> LoopConfig {
        LoopConfig::symmetric(
            PlantSpec::Thesis(Axis::X),
            0.001,
            1,
            1.0,
            0.0,
            10.0,
            0.0,
            1.0,
        )
    }

    /// run's design grid binds at be = 30 (its top); widening finds an optimum
    /// inside a larger grid or says which edge still binds.
    #[test]
    fn widening_moves_off_the_edge_or_reports_it() {
        let (ke, be) = main_job_grid();
        let plain = recommend(&run_template(), &ke, &be).unwrap();
        assert_eq!(plain.be, 30.0, "{plain:?}");
        let w = recommend_widening(&run_template(), &ke, &be, 3).unwrap();
        assert!(w.widened >= 1, "{w:?}");
        assert!(w.pick.rho_d <= plain.rho_d, "{w:?} vs {plain:?}");
        match &w.binding_edge {
            None => assert!(
                w.pick.be < w.grid_top.1 && w.pick.ke < w.grid_top.0,
                "{w:?}"
            ),
            Some(_) => assert_eq!(w.widened, 3),
        }
        // Zero widenings allowed: the edge is reported.
        let z = recommend_widening(&run_template(), &ke, &be, 0).unwrap();
        assert_eq!(z.binding_edge.as_deref(), Some("be"));
        assert_eq!(z.pick, plain);
    }
}
