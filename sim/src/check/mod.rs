//! Post-run checks: replay a recording against the model, decide whether the run is
//! complete, classify what was observed, and judge it against the prediction.

pub mod agreement;
pub mod classify;
pub mod compare;
pub mod completeness;
pub mod guard;
pub mod rate_tolerance;
pub mod realized;
pub mod tdpa_verdict;

pub use agreement::{judge, CheckStatus, Judgement};
pub use classify::{classify, Classification, ClassifyInput, Observed};
pub use compare::{
    check_replay, check_replay_corrected, check_replay_shaped, check_replay_with_watchdog,
    ReplayReport,
};
pub use completeness::{assess, Completeness, CompletenessInput, FileTicks, ServerEnd};
pub use guard::{stability_guard, GuardError, GuardNote};
pub use rate_tolerance::{
    fit_short_of_half_period, min_rate_span_s, rate_check, saturated_in_window, RateCheck,
};
pub use realized::{realized_rate, RealizedRate};
pub use tdpa_verdict::{tdpa_prediction, TdpaPrediction};
