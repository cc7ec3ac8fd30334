//! The steady state (final value) of a step response: either known analytically
//! (e.g. [`crate::netloop::charpoly::steady_state_c1`], the final-value theorem on
//! the closed loop) or estimated from the tail of the record.
//!
//! **Definition.** The steady state is `y_ss = lim_{t→∞} y(t)`. From a finite record
//! it is estimated as the last sample, and accepted only if the tail (the last
//! `tail_fraction` of the samples, at least 2) is flat: its spread (max − min) is at
//! most `rel_tol · |y_last − initial|`. A record that has not flattened out
//! (still moving, oscillating or diverging) has no estimated steady state.

use super::response::SampledResponse;
use serde::Serialize;

/// Where the final value used by the metrics comes from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum FinalValue {
    /// Known in advance (analytic), in the signal's unit.
    Known(f64),
    /// Estimated from the record's tail.
    FromTail(TailOptions),
}

/// How the final value is estimated from the tail of a record.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TailOptions {
    /// Fraction of the samples (from the end) forming the tail, in (0, 1].
    pub tail_fraction: f64,
    /// Largest accepted tail spread, as a fraction of `|y_last − initial|`.
    pub rel_tol: f64,
}

impl Default for TailOptions {
    /// The last 10 % of the record must stay within 0.1 % of the step size: ten times
    /// finer than the tightest band (2 %) the metrics use.
    fn default() -> TailOptions {
        TailOptions {
            tail_fraction: 0.1,
            rel_tol: 1e-3,
        }
    }
}

/// Why no steady state could be estimated.
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize)]
pub enum SteadyStateError {
    /// Fewer than two samples.
    #[error("a tail estimate needs at least 2 samples (got {0})")]
    TooShort(usize),
    /// Options out of range.
    #[error("tail options out of range: fraction {tail_fraction}, rel_tol {rel_tol}")]
    BadOptions {
        /// The given tail fraction.
        tail_fraction: f64,
        /// The given relative tolerance.
        rel_tol: f64,
    },
    /// The last sample equals the initial value: no net change to normalise by.
    #[error("the record ends at its initial value: no net change")]
    NoNetChange,
    /// The tail still moves (drift, oscillation, divergence).
    #[error(
        "the tail has not settled: spread {spread_fraction:.3e} of the step (limit {rel_tol:e})"
    )]
    NotConverged {
        /// Tail spread / |y_last − initial|.
        spread_fraction: f64,
        /// The limit it exceeded.
        rel_tol: f64,
    },
}

/// Estimates the final value from the tail of `resp` (see the module docs).
pub fn estimate_final_value(
    resp: &SampledResponse,
    opts: &TailOptions,
) -> Result<f64, SteadyStateError> {
    let n = resp.len();
    if n < 2 {
        return Err(SteadyStateError::TooShort(n));
    }
    let ok = opts.tail_fraction > 0.0
        && opts.tail_fraction <= 1.0
        && opts.rel_tol.is_finite()
        && opts.rel_tol >= 0.0;
    if !ok {
        return Err(SteadyStateError::BadOptions {
            tail_fraction: opts.tail_fraction,
            rel_tol: opts.rel_tol,
        });
    }
    let y = resp.values();
    let last = y[n - 1];
    let change = (last - resp.initial()).abs();
    if change == 0.0 {
        return Err(SteadyStateError::NoNetChange);
    }
    let m = ((opts.tail_fraction * n as f64).ceil() as usize).clamp(2, n);
    let tail = &y[n - m..];
    let (lo, hi) = tail
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let spread_fraction = (hi - lo) / change;
    if spread_fraction.is_finite() && spread_fraction <= opts.rel_tol {
        Ok(last)
    } else {
        Err(SteadyStateError::NotConverged {
            spread_fraction: if spread_fraction.is_finite() {
                spread_fraction
            } else {
                f64::MAX
            },
            rel_tol: opts.rel_tol,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_order(tau: f64, dt: f64, n: usize) -> SampledResponse {
        let y = (0..n)
            .map(|i| 1.0 - (-(i as f64 * dt) / tau).exp())
            .collect();
        SampledResponse::uniform(0.0, dt, y, 0.0).unwrap()
    }

    #[test]
    fn converged_first_order_tail() {
        let r = first_order(1.0, 0.01, 2000); // 20 τ
        let v = estimate_final_value(&r, &TailOptions::default()).unwrap();
        assert!((v - 1.0).abs() < 1e-8);
    }

    #[test]
    fn short_record_is_refused() {
        // 3 τ: the tail still rises by ~1.5 % of the step.
        let r = first_order(1.0, 0.01, 300);
        assert!(matches!(
            estimate_final_value(&r, &TailOptions::default()),
            Err(SteadyStateError::NotConverged { .. })
        ));
    }

    #[test]
    fn oscillation_and_degenerate_cases() {
        let y: Vec<f64> = (0..1000)
            .map(|i| 1.0 + 0.5 * (i as f64 * 0.3).sin())
            .collect();
        let r = SampledResponse::uniform(0.0, 0.01, y, 0.0).unwrap();
        assert!(estimate_final_value(&r, &TailOptions::default()).is_err());
        let r = SampledResponse::uniform(0.0, 0.01, vec![0.0, 0.0], 0.0).unwrap();
        assert_eq!(
            estimate_final_value(&r, &TailOptions::default()),
            Err(SteadyStateError::NoNetChange)
        );
        let r = SampledResponse::uniform(0.0, 0.01, vec![1.0], 0.0).unwrap();
        assert_eq!(
            estimate_final_value(&r, &TailOptions::default()),
            Err(SteadyStateError::TooShort(1))
        );
        let r = first_order(1.0, 0.01, 100);
        let bad = TailOptions {
            tail_fraction: 0.0,
            rel_tol: 1e-3,
        };
        assert!(matches!(
            estimate_final_value(&r, &bad),
            Err(SteadyStateError::BadOptions { .. })
        ));
    }
}
