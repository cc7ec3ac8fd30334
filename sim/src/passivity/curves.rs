//! The criteria versus frequency for one coupling: data for plots.
//!
//! Figures 3-6..3-8 ("Passivity for the x/y/z-axis") are, by the text of §3.6, maps
//! over `Ke ∈ [0, 1400] (step 1) × be ∈ [0, 25] (step 0.1)` (x; y and z likewise) of
//! where (3-37) holds over `[0, 2π]`: their data is a [`super::region::RegionMap`] on
//! [`super::region::RegionAxes::thesis_figure`]. This module gives the complementary
//! per-frequency view at one `(Ke, be)`: `Re g11(ω)`, `Re g22(ω)` (Tables 3-1..3-3
//! are their extremes) and the (3-37) and (3-13) quantities.

use super::criteria::evaluate;
use super::grid::FrequencyGrid;
use super::immittance::TwoPort;
use super::PassivityError;
use crate::netloop::Coupling;
use serde::{Deserialize, Serialize};

/// Criterion quantities along a frequency grid for one coupling (both users).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrequencyCurves {
    /// Coupling spring, N/m.
    pub ke_n_per_m: f64,
    /// Coupling damper, N·s/m.
    pub be_n_s_per_m: f64,
    /// Name of the grid.
    pub grid: String,
    /// ω, rad/sample.
    pub omega_rad_per_sample: Vec<f64>,
    /// `Re g11(ω)` ((3-8), (3-11)), (m/s)/N.
    pub re_g11: Vec<f64>,
    /// `Re g22(ω)` ((3-9), (3-12)), (m/s)/N.
    pub re_g22: Vec<f64>,
    /// (3-37) left-hand side `Re g11 Re g22 − |g12 + g21*|²/4`, (m/s)²/N².
    pub cross_3_37: Vec<f64>,
    /// (3-13) left-hand side `2 Re g11 Re g22 − Re(g12 g21) − |g12 g21|`, (m/s)²/N².
    pub llewellyn_3_13: Vec<f64>,
    /// Llewellyn's `η`; `None` where `g12 g21 = 0`.
    pub eta: Vec<Option<f64>>,
    /// Utilization `ρ` of (3-13) (≤ 1 passes); `None` where no scale passes.
    pub utilization: Vec<Option<f64>>,
}

/// The curves for equal couplings `coupling` on both sides of `two_port`.
pub fn frequency_curves(
    two_port: &TwoPort,
    coupling: Coupling,
    grid: &FrequencyGrid,
) -> Result<FrequencyCurves, PassivityError> {
    if !(coupling.ke.is_finite() && coupling.be.is_finite()) {
        return Err(PassivityError::BadArgument(format!(
            "coupling must be finite (got Ke = {}, be = {})",
            coupling.ke, coupling.be
        )));
    }
    let mut c = FrequencyCurves {
        ke_n_per_m: coupling.ke,
        be_n_s_per_m: coupling.be,
        grid: grid.name.clone(),
        omega_rad_per_sample: grid.omega_rad_per_sample.clone(),
        re_g11: Vec::with_capacity(grid.len()),
        re_g22: Vec::with_capacity(grid.len()),
        cross_3_37: Vec::with_capacity(grid.len()),
        llewellyn_3_13: Vec::with_capacity(grid.len()),
        eta: Vec::with_capacity(grid.len()),
        utilization: Vec::with_capacity(grid.len()),
    };
    for &w in &grid.omega_rad_per_sample {
        let v = evaluate(&two_port.matrix(w, coupling, coupling)?);
        c.re_g11.push(v.re_g11);
        c.re_g22.push(v.re_g22);
        c.cross_3_37.push(v.cross_3_37);
        c.llewellyn_3_13.push(v.llewellyn_3_13);
        c.eta.push(v.eta);
        c.utilization.push(v.utilization_3_13);
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passivity::immittance::TwoPortOptions;
    use crate::plant::{Axis, PlantSpec};

    #[test]
    fn thesis_chapter_4_coupling_passes_coarse_and_fails_fine() {
        // Ke = 1 N/m, be = 17 N·s/m: the thesis's chapter-4 design point.
        let tp = TwoPort::from_plant(&PlantSpec::Thesis(Axis::X), Axis::X, TwoPortOptions::THESIS)
            .unwrap();
        let c = Coupling { ke: 1.0, be: 17.0 };
        let coarse = frequency_curves(&tp, c, &FrequencyGrid::thesis_coarse()).unwrap();
        assert_eq!(coarse.re_g11.len(), 21);
        assert!(coarse.llewellyn_3_13.iter().all(|&v| v >= 0.0));
        assert!(coarse.cross_3_37.iter().all(|&v| v >= 0.0));
        let fine = frequency_curves(&tp, c, &FrequencyGrid::fine()).unwrap();
        let worst = fine
            .utilization
            .iter()
            .map(|u| u.unwrap())
            .fold(0.0, f64::max);
        assert!(worst > 1.2, "{worst}");
        assert!(fine.llewellyn_3_13.iter().any(|&v| v < 0.0));
        assert!(frequency_curves(
            &tp,
            Coupling {
                ke: f64::NAN,
                be: 0.0
            },
            &FrequencyGrid::fine()
        )
        .is_err());
    }
}
