//! Two-port passivity and unconditional stability of the networked haptic display
//! (thesis chapter 3), and the Colgate–Schenkel bound of chapter 1. Pure computation.
//!
//! * [`admittance`] — a device velocity/force TF discretized (backward rectangular as
//!   the thesis did (3-15), exact ZOH, or Tustin) and evaluated at `z = e^{jω}` with
//!   its `(z − 1)` factors kept exact.
//! * [`immittance`] — the admittance matrix `G` of (3-14) at `z = e^{jω}`, with the
//!   hold (3-23), the coupling (3-42) and the delay (3-32).
//! * [`criteria`] — passivity (3-8), (3-9), (3-37) and Llewellyn's unconditional
//!   stability (3-11)..(3-13) for one matrix.
//! * [`grid`] — frequency grids: the thesis's `0..2π` step `0.1π`, and a fine grid
//!   that reaches down to `ω = 1e-6` rad/sample.
//! * [`region`] — the `(Ke, be)` region where the criteria hold over a grid, exactly
//!   (one slab per frequency) and by brute force; maps and bounding boxes.
//! * [`low_frequency`] — the analytic `ω → 0⁺` limit of that region.
//! * [`curves`] — `Re g11(ω)`, `Re g22(ω)` and the criterion quantities versus `ω`.
//! * [`tables`] — Tables 3-1..3-3 and the chapter's `(Ke, be)` bounds, ours beside
//!   the thesis's.
//! * [`benchmark`] — the §3.5 first-order benchmark in the thesis's closed forms
//!   (3-17), (3-35), (3-38)..(3-41), printed and corrected.
//! * [`colgate`] — `b > K·T/2 + |B|` (1-6), (1-7) and the frequency form (1-2)..(1-5).
//!
//! Conventions: `ω` is in rad/sample (`z = e^{jω}`, the thesis's chapter-3
//! convention); `T` is in s; `Ke` in N/m, `be` in N·s/m; the immittance entries are
//! admittances, (m/s)/N. Every reading of a typo or gap is written next to the code
//! and collected in `docs/passivity.md`.

#![deny(missing_docs)]

pub mod admittance;
pub mod benchmark;
pub mod colgate;
pub mod criteria;
pub mod curves;
pub mod grid;
pub mod immittance;
pub mod low_frequency;
pub mod region;
#[cfg(test)]
mod report;
pub mod tables;

pub use admittance::{DiscreteAdmittance, HdDiscretization, ZFactored};
pub use criteria::{evaluate, CriteriaValues};
pub use curves::{frequency_curves, FrequencyCurves};
pub use grid::FrequencyGrid;
pub use immittance::{
    coupling_impedance, HoldModel, ImmittanceMatrix, ImmittanceSample, TwoPort, TwoPortOptions,
};
pub use low_frequency::{low_frequency_slab, LowFrequencySlab};
pub use region::{
    region_bounds, region_map, region_map_brute, thesis_bounds, RegionAxes, RegionBounds,
    RegionMap, Slab, Slabs,
};
pub use tables::{thesis_region_rows, thesis_tables, RegionRow, TableRow};

/// Why a passivity computation was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PassivityError {
    /// The sample period is not a finite positive number of seconds.
    #[error("sample period must be finite and > 0 s (got {0})")]
    BadPeriod(f64),
    /// The device transfer function cannot be used (not in `s`, improper, zero or
    /// non-finite coefficients, or the discretization failed).
    #[error("device transfer function: {0}")]
    BadPlant(String),
    /// An entry of the immittance matrix has a pole at this frequency (e.g. the
    /// coupling's integrator at `ω = 0` when the device has no zero at `s = 0`).
    #[error("immittance matrix is singular at ω = {omega_rad_per_sample} rad/sample")]
    Singular {
        /// The frequency, rad/sample.
        omega_rad_per_sample: f64,
    },
    /// A frequency grid was empty, non-finite, or had bad parameters.
    #[error("frequency grid: {0}")]
    BadGrid(String),
    /// A `(Ke, be)` axis was empty, non-finite or not strictly increasing.
    #[error("(Ke, be) axes: {0}")]
    BadAxes(String),
    /// A numeric argument was not finite (or out of its range).
    #[error("bad argument: {0}")]
    BadArgument(String),
    /// The analytic result asked for does not apply to this configuration.
    #[error("not applicable: {0}")]
    NotApplicable(String),
}
