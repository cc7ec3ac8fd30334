//! Post-run checks: replay a recording against the model, and classify what was
//! observed against the prediction.

pub mod classify;
pub mod compare;
pub mod realized;

pub use classify::{classify, Classification, ClassifyInput, Observed};
pub use compare::{check_replay, check_replay_with_watchdog, ReplayReport};
