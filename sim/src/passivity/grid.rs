//! Frequency grids in rad/sample.
//!
//! * [`FrequencyGrid::thesis_coarse`] — §3.6 item (3): `0` to `2π`, step `0.1π`
//!   (21 points, `k·0.1π` exactly, not accumulated).
//! * [`FrequencyGrid::fine`] — log-spaced from `1e-6` to `1` rad/sample (100 points
//!   per decade) merged with `kπ/2000`, `k = 1..2000` (2601 points in all).
//!
//! The criteria are real-rational in `cos ω`, `sin ω`, so `ω` and `2π − ω` give
//! complex-conjugate entries and the same criterion values: `(0, π]` suffices and the
//! fine grid stops at `π`. The coarse grid keeps the thesis's full `[0, 2π]` so that
//! its minima and maxima are taken over exactly the printed grid.
//!
//! Why these fine-grid choices: the coarse grid's lowest non-zero frequency is
//! `0.1π = 0.314` rad/sample (31.4 rad/s at T = 0.01 s), 30 times the PHANToM's slow
//! pole (≈ 1 rad/s = 0.01 rad/sample), and the region is set there and at `ω → 0⁺`.
//! `1e-6` is low enough that the lowest sample's constraint agrees with the analytic
//! `ω → 0⁺` limit ([`super::low_frequency`]) to about 1e-6 relative; the region
//! bounds change by less than 1e-6 relative when the grid is made ten times denser
//! (both tested in [`super::region`]).

use super::PassivityError;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The thesis's step, `0.1π` rad/sample.
pub const THESIS_STEP_RAD_PER_SAMPLE: f64 = 0.1 * PI;

/// Lowest frequency of [`FrequencyGrid::fine`], rad/sample.
pub const FINE_LOWEST_RAD_PER_SAMPLE: f64 = 1e-6;

/// A named list of frequencies in rad/sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrequencyGrid {
    /// Short name used in reports (`thesis-coarse`, `fine`, …).
    pub name: String,
    /// The frequencies, rad/sample.
    pub omega_rad_per_sample: Vec<f64>,
}

impl FrequencyGrid {
    /// A grid from explicit frequencies (rad/sample): non-empty and finite.
    pub fn new(name: &str, omega_rad_per_sample: Vec<f64>) -> Result<Self, PassivityError> {
        if omega_rad_per_sample.is_empty() {
            return Err(PassivityError::BadGrid("no frequencies".into()));
        }
        if let Some(w) = omega_rad_per_sample.iter().find(|w| !w.is_finite()) {
            return Err(PassivityError::BadGrid(format!("non-finite ω = {w}")));
        }
        Ok(FrequencyGrid {
            name: name.to_string(),
            omega_rad_per_sample,
        })
    }

    /// `k·0.1π`, `k = 0..=20`: the thesis's grid over `[0, 2π]`.
    pub fn thesis_coarse() -> Self {
        FrequencyGrid {
            name: "thesis-coarse".into(),
            omega_rad_per_sample: (0..=20).map(|k| k as f64 * 0.1 * PI).collect(),
        }
    }

    /// The default fine grid: `fine_with(1e-6, 100, 2000)`.
    pub fn fine() -> Self {
        let mut g = FrequencyGrid::fine_with(FINE_LOWEST_RAD_PER_SAMPLE, 100, 2000)
            .expect("constant arguments are valid");
        g.name = "fine".into();
        g
    }

    /// Log-spaced from `lowest` to 1 rad/sample with `per_decade` points per decade
    /// (both ends included), merged with `kπ/n_linear`, `k = 1..=n_linear`; sorted,
    /// exact duplicates removed. Needs `0 < lowest < 1`, `per_decade ≥ 1`,
    /// `n_linear ≥ 1`.
    pub fn fine_with(
        lowest_rad_per_sample: f64,
        per_decade: usize,
        n_linear: usize,
    ) -> Result<Self, PassivityError> {
        if !(lowest_rad_per_sample > 0.0 && lowest_rad_per_sample < 1.0) {
            return Err(PassivityError::BadGrid(format!(
                "lowest frequency must be in (0, 1) rad/sample (got {lowest_rad_per_sample})"
            )));
        }
        if per_decade == 0 || n_linear == 0 {
            return Err(PassivityError::BadGrid(
                "per_decade and n_linear must be ≥ 1".into(),
            ));
        }
        let decades = -lowest_rad_per_sample.log10();
        let n_log = (decades * per_decade as f64).ceil().max(1.0) as usize;
        let lo = lowest_rad_per_sample.log10();
        let mut w: Vec<f64> = (0..=n_log)
            .map(|i| 10f64.powf(lo + (0.0 - lo) * i as f64 / n_log as f64))
            .collect();
        w.extend((1..=n_linear).map(|k| k as f64 * PI / n_linear as f64));
        w.sort_by(f64::total_cmp);
        w.dedup();
        Ok(FrequencyGrid {
            name: format!("fine({lowest_rad_per_sample:e},{per_decade}/decade,{n_linear})"),
            omega_rad_per_sample: w,
        })
    }

    /// `n` equally spaced points from `lo` to `hi` (rad/sample), both included.
    pub fn linear(lo: f64, hi: f64, n: usize) -> Result<Self, PassivityError> {
        if !(lo.is_finite() && hi.is_finite() && hi > lo) || n < 2 {
            return Err(PassivityError::BadGrid(format!(
                "linear grid needs finite lo < hi and n ≥ 2 (got {lo}, {hi}, {n})"
            )));
        }
        Ok(FrequencyGrid {
            name: format!("linear({lo},{hi},{n})"),
            omega_rad_per_sample: (0..n)
                .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
                .collect(),
        })
    }

    /// The same grid without the frequencies below `min` (rad/sample).
    pub fn at_or_above(&self, min_rad_per_sample: f64) -> Result<Self, PassivityError> {
        FrequencyGrid::new(
            &format!("{}≥{min_rad_per_sample}", self.name),
            self.omega_rad_per_sample
                .iter()
                .copied()
                .filter(|&w| w >= min_rad_per_sample)
                .collect(),
        )
    }

    /// Number of frequencies.
    pub fn len(&self) -> usize {
        self.omega_rad_per_sample.len()
    }

    /// True when there are no frequencies (never, for a grid built here).
    pub fn is_empty(&self) -> bool {
        self.omega_rad_per_sample.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coarse_grid_is_the_thesis_grid() {
        let g = FrequencyGrid::thesis_coarse();
        assert_eq!(g.len(), 21);
        assert_eq!(g.omega_rad_per_sample[0], 0.0);
        assert!((g.omega_rad_per_sample[1] - THESIS_STEP_RAD_PER_SAMPLE).abs() < 1e-15);
        assert!((g.omega_rad_per_sample[20] - 2.0 * PI).abs() < 1e-14);
    }

    #[test]
    fn fine_grid_reaches_low_frequencies() {
        let g = FrequencyGrid::fine();
        assert_eq!(g.len(), 2601);
        let w = &g.omega_rad_per_sample;
        assert!((w[0] - 1e-6).abs() < 1e-18);
        assert!((w[w.len() - 1] - PI).abs() < 1e-15);
        assert!(w.windows(2).all(|p| p[0] < p[1]));
        assert!(w.iter().filter(|&&x| x < 0.1 * PI).count() > 600);
    }

    #[test]
    fn bad_grids_are_errors() {
        assert!(FrequencyGrid::new("e", vec![]).is_err());
        assert!(FrequencyGrid::new("n", vec![0.1, f64::NAN]).is_err());
        assert!(FrequencyGrid::fine_with(0.0, 10, 10).is_err());
        assert!(FrequencyGrid::fine_with(1e-3, 0, 10).is_err());
        assert!(FrequencyGrid::linear(1.0, 0.5, 10).is_err());
        assert!(FrequencyGrid::thesis_coarse().at_or_above(10.0).is_err());
    }
}
