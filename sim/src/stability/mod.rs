//! Stability tests on characteristic polynomials.
//!
//! * [`decide`] — the verdict every caller uses: the f64 Jury table when its running
//!   error bound certifies every comparison ([`jury_checked`]), otherwise the
//!   certified winding count ([`winding`]).
//! * [`jury`] — the table-keeping Jury test (thesis 4-46..4-50), for display.
//! * [`jury_fast`] — the plain allocation-free f64 Jury verdict (the pre-#14 map
//!   path, kept for the benchmark's baseline).

pub mod decide;
pub mod jury;
pub mod jury_checked;
pub mod jury_fast;
pub mod winding;

pub use decide::{decide, verdict, Decision, Method, MARGINAL_TOL};
pub use jury::{jury, jury_with_tol, roots_verdict, JuryResult, Verdict, JURY_REL_TOL};
pub use jury_fast::jury_verdict;
