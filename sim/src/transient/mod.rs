//! Transient response of the two-user loop (thesis ch. 5) as pure computation.
//!
//! * [`response`] — a sampled step response (times in s after the step).
//! * [`steady`] — the steady state: known analytically or estimated from the tail.
//! * [`metrics`] — Mp, tp, ts(5 %), ts(2 %), rise times, t_delay, with typed reasons
//!   when a metric does not exist for a response.
//! * [`loop_response`] — `C_1` ("the response of system 1") and the ramp error, run
//!   by the same per-tick loop as the networked system.
//! * [`thesis_data`] — the printed Tables 4-1..4-5 and 5-1..5-5.
//! * [`tables`] — their reproduction, ours beside the thesis's.
//! * [`figures`] — the data of Figures 5-1..5-19.
//!
//! Definitions and readings: `docs/transient.md`.

pub mod figures;
pub mod loop_response;
pub mod metrics;
pub mod response;
pub mod steady;
pub mod tables;
pub mod thesis_data;

pub use metrics::{
    step_metrics, MetricsError, MetricsOptions, Peak, Reconstruction, StepMetrics, Unavailable,
};
pub use response::{ResponseError, SampledResponse};
pub use steady::{estimate_final_value, FinalValue, SteadyStateError, TailOptions};
