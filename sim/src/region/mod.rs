//! Stability regions over a (Ke, be) grid (the thesis's Figures 4-4..4-8).
//!
//! * [`affine`] — the characteristic polynomial as `A + Ke·B + be·C`, exact because
//!   the loop is linear in the coupling numerator `h = (be + T Ke) z − be`.
//! * [`jury_map`] — the Jury verdict at every grid point, optionally of the
//!   radius-scaled polynomial (ρ ≤ r regions), serial or parallel with rayon.

pub mod affine;
pub mod jury_map;

pub use affine::{AffineCharPoly, AffineError};
pub use jury_map::{jury_map, jury_map_serial, thesis_grid, Grid, JuryMap};
