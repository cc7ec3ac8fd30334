//! Stability tests on characteristic polynomials.

pub mod jury;
pub mod jury_fast;

pub use jury::{jury, jury_with_tol, roots_verdict, JuryResult, Verdict, JURY_REL_TOL};
pub use jury_fast::jury_verdict;
