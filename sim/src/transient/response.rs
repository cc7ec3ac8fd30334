//! A sampled step response: sample times in s relative to the step instant, the
//! sampled values, and the value the signal held before the step.

use serde::Serialize;

/// Why a sampled response was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResponseError {
    /// No samples.
    #[error("the response has no samples")]
    Empty,
    /// Times and values have different lengths.
    #[error("{times} sample times but {values} values")]
    LengthMismatch {
        /// Number of times.
        times: usize,
        /// Number of values.
        values: usize,
    },
    /// A time, a value or the initial value is NaN or infinite.
    #[error("{what} at index {index} is not finite")]
    NotFinite {
        /// `"time"`, `"value"` or `"initial value"`.
        what: &'static str,
        /// Sample index (0 for the initial value).
        index: usize,
    },
    /// Sample times do not increase strictly.
    #[error("sample times must increase strictly (index {index})")]
    NotIncreasing {
        /// First index whose time is not greater than its predecessor's.
        index: usize,
    },
    /// The first sample lies before the step instant (t < 0).
    #[error("first sample at {t_s} s lies before the step instant (t = 0)")]
    BeforeStep {
        /// The offending time, s.
        t_s: f64,
    },
    /// A uniform sampling period that is not finite and positive.
    #[error("sampling period must be finite and > 0 s (got {0})")]
    BadPeriod(f64),
}

/// A step response sampled at strictly increasing times `t_s[i] ≥ 0` (s after the
/// step instant), with `values[i]` in the signal's unit (N for the VE force) and
/// `initial` the value before the step. All numbers are finite (checked).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledResponse {
    t_s: Vec<f64>,
    values: Vec<f64>,
    initial: f64,
}

impl SampledResponse {
    /// Builds a response from explicit sample times (s after the step) and values.
    pub fn new(
        t_s: Vec<f64>,
        values: Vec<f64>,
        initial: f64,
    ) -> Result<SampledResponse, ResponseError> {
        if t_s.len() != values.len() {
            return Err(ResponseError::LengthMismatch {
                times: t_s.len(),
                values: values.len(),
            });
        }
        if t_s.is_empty() {
            return Err(ResponseError::Empty);
        }
        if !initial.is_finite() {
            return Err(ResponseError::NotFinite {
                what: "initial value",
                index: 0,
            });
        }
        for (i, (t, v)) in t_s.iter().zip(&values).enumerate() {
            if !t.is_finite() {
                return Err(ResponseError::NotFinite {
                    what: "time",
                    index: i,
                });
            }
            if !v.is_finite() {
                return Err(ResponseError::NotFinite {
                    what: "value",
                    index: i,
                });
            }
            if i > 0 && *t <= t_s[i - 1] {
                return Err(ResponseError::NotIncreasing { index: i });
            }
        }
        if t_s[0] < 0.0 {
            return Err(ResponseError::BeforeStep { t_s: t_s[0] });
        }
        Ok(SampledResponse {
            t_s,
            values,
            initial,
        })
    }

    /// Builds a uniformly sampled response: sample `i` at `t0_s + i·period_s`.
    pub fn uniform(
        t0_s: f64,
        period_s: f64,
        values: Vec<f64>,
        initial: f64,
    ) -> Result<SampledResponse, ResponseError> {
        if !(period_s.is_finite() && period_s > 0.0) {
            return Err(ResponseError::BadPeriod(period_s));
        }
        let t = (0..values.len())
            .map(|i| t0_s + i as f64 * period_s)
            .collect();
        SampledResponse::new(t, values, initial)
    }

    /// Sample times, s after the step instant.
    pub fn times_s(&self) -> &[f64] {
        &self.t_s
    }

    /// Sample values, in the signal's unit.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The value before the step, in the signal's unit.
    pub fn initial(&self) -> f64 {
        self.initial
    }

    /// Number of samples (≥ 1).
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Always false: a response has at least one sample. Present for clippy's
    /// `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Time of the last sample, s after the step.
    pub fn end_s(&self) -> f64 {
        self.t_s[self.t_s.len() - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_bad_input() {
        assert_eq!(
            SampledResponse::new(vec![], vec![], 0.0),
            Err(ResponseError::Empty)
        );
        assert!(matches!(
            SampledResponse::new(vec![0.0], vec![1.0, 2.0], 0.0),
            Err(ResponseError::LengthMismatch { .. })
        ));
        assert_eq!(
            SampledResponse::new(vec![0.0, 1.0], vec![1.0, f64::NAN], 0.0),
            Err(ResponseError::NotFinite {
                what: "value",
                index: 1
            })
        );
        assert_eq!(
            SampledResponse::new(vec![0.0, 0.0], vec![1.0, 1.0], 0.0),
            Err(ResponseError::NotIncreasing { index: 1 })
        );
        assert!(matches!(
            SampledResponse::new(vec![-0.5, 0.0], vec![1.0, 1.0], 0.0),
            Err(ResponseError::BeforeStep { .. })
        ));
        assert!(matches!(
            SampledResponse::new(vec![0.0], vec![1.0], f64::INFINITY),
            Err(ResponseError::NotFinite { .. })
        ));
        assert_eq!(
            SampledResponse::uniform(0.0, 0.0, vec![1.0], 0.0),
            Err(ResponseError::BadPeriod(0.0))
        );
    }

    #[test]
    fn uniform_times() {
        let r = SampledResponse::uniform(0.0, 0.25, vec![0.0, 1.0, 2.0], 0.0).unwrap();
        assert_eq!(r.times_s(), &[0.0, 0.25, 0.5]);
        assert_eq!(r.end_s(), 0.5);
        assert_eq!(r.len(), 3);
        assert!(!r.is_empty());
    }
}
