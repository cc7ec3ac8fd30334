//! Step-response metrics of a sampled response.
//!
//! # Definitions
//!
//! Let `y[i]` be the samples at times `t[i]` (s after the step instant, strictly
//! increasing, `t[0] ≥ 0`), `y0` the value before the step and `y_ss` the final value
//! (steady state, see [`super::steady`]). All metrics use the normalised response
//! `u[i] = (y[i] − y0)/(y_ss − y0)` (0 before the step, 1 in steady state), so they
//! hold for steps of either sign and any unit.
//!
//! * **Maximum overshoot `Mp`** — the peak value `y[i*]` in the signal's unit (N for
//!   a force: the thesis's Tables 5-x print `Mp (N)` as the peak force, e.g. 1.2132 N
//!   for a 1 N final value), where `i*` is the first index of `max u`. Reported only
//!   when the peak exceeds the final value, `u[i*] > 1 + overshoot_threshold`
//!   (otherwise: no overshoot, the thesis's "-"), and only when the record has
//!   converged (`|u_last − 1| ≤ convergence_band`), since the peak of a record that
//!   has not converged may still be exceeded. The percent overshoot
//!   `100·(u[i*] − 1)` is given alongside.
//! * **Peak time `tp`** — `t[i*]`, the first time the maximum is attained.
//! * **Settling time `ts(p)`, p = 5 %, 2 %** — the time after which the response stays
//!   within `±p·|y_ss − y0|` of `y_ss` up to the end of the record. Reported only if
//!   the last sample is inside the band and the response has stayed inside for at
//!   least `min_settled_fraction` of the record (otherwise the record is too short to
//!   tell). The thesis's wording is "settling time with 2 or 5 percent of error
//!   against the input": for a unit step with `y_ss = 1` the two bands coincide.
//! * **Rise time** — three variants, because texts differ:
//!   `tr(10–90 %)` = `t(0.9) − t(0.1)` (the usual one for overdamped responses);
//!   `tr(0–100 %)` = `t(1.0)` (the usual one for underdamped responses; unavailable
//!   for a response that approaches from below and never reaches `y_ss`);
//!   `t(90 %)` = `t(0.9)`, the time from the step to 90 % of the final value (the
//!   thesis's column t_r, see `docs/transient.md`). Here `t(λ)` is the first time
//!   `u ≥ λ`.
//! * **Delay time `t_delay`** — `t(0.5)`, the time to reach 50 % of the final value
//!   (classical definition).
//!
//! # Between samples
//!
//! [`Reconstruction::Hold`] treats the signal as a staircase `y(t) = y[i]` on
//! `[t[i], t[i+1])`: exact for a zero-order-held signal such as the VE force `C_1`
//! (4-13), and every event time is a sample instant. [`Reconstruction::Linear`]
//! interpolates linearly between samples (for samples of a continuous signal). The
//! peak is a sample in both. A crossing at the first sample is reported at `t[0]`.
//!
//! # Robustness
//!
//! Each metric is a `Result<_, Unavailable>` with a typed reason (no overshoot, never
//! reached, not settled, not converged, record too short); nothing panics and no
//! metric is NaN: the inputs are finite by construction of [`SampledResponse`], and a
//! final value equal to the initial one, or an ill-conditioned normalisation, is a
//! [`MetricsError`].

use super::response::SampledResponse;
use super::steady::{estimate_final_value, FinalValue, SteadyStateError};
use serde::Serialize;

/// How the signal is reconstructed between samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Reconstruction {
    /// Zero-order hold (staircase): exact for held signals; events at sample instants.
    Hold,
    /// Linear interpolation between samples.
    Linear,
}

/// Options of [`step_metrics`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MetricsOptions {
    /// Signal between samples.
    pub reconstruction: Reconstruction,
    /// An overshoot counts when `max u > 1 + overshoot_threshold` (fraction of the
    /// step size).
    pub overshoot_threshold: f64,
    /// `Mp`/`tp` need `|u_last − 1| ≤ convergence_band` (fraction of the step size).
    pub convergence_band: f64,
    /// A settling time needs the response to stay in its band for at least this
    /// fraction of the record's duration, in [0, 1).
    pub min_settled_fraction: f64,
}

impl Default for MetricsOptions {
    /// Hold; overshoot above 1e-9 of the step (rounding level); convergence within the
    /// 2 % band; the last 10 % of the record in band to confirm a settling time.
    fn default() -> MetricsOptions {
        MetricsOptions {
            reconstruction: Reconstruction::Hold,
            overshoot_threshold: 1e-9,
            convergence_band: 0.02,
            min_settled_fraction: 0.1,
        }
    }
}

/// Why one metric has no value for this response.
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize)]
pub enum Unavailable {
    /// The response never exceeds its final value (beyond the threshold).
    #[error("no overshoot: the maximum is {peak_fraction:.6} of the step")]
    NoOvershoot {
        /// `max u`.
        peak_fraction: f64,
    },
    /// The record does not end near the final value, so its peak is not final.
    #[error("not converged: the record ends {end_error_fraction:.3e} of the step away from the final value (band {band})")]
    NotConverged {
        /// `|u_last − 1|`.
        end_error_fraction: f64,
        /// The convergence band.
        band: f64,
    },
    /// The normalised response never reaches the level.
    #[error("never reaches {level_fraction} of the final value")]
    NeverReached {
        /// The level λ.
        level_fraction: f64,
    },
    /// The last sample is outside the band.
    #[error("not settled: the last sample is outside the ±{band_fraction} band")]
    NotSettled {
        /// The band p.
        band_fraction: f64,
    },
    /// The response entered the band for good too close to the end of the record.
    #[error("settling unconfirmed: in the ±{band_fraction} band only from {entered_s} s to the record's end at {record_end_s} s")]
    SettlingUnconfirmed {
        /// The band p.
        band_fraction: f64,
        /// When it entered, s.
        entered_s: f64,
        /// End of the record, s.
        record_end_s: f64,
    },
}

/// Why no metrics at all could be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// The final value is NaN or infinite.
    #[error("final value {0} is not finite")]
    NonFiniteFinal(f64),
    /// Final and initial values coincide (to rounding): nothing to normalise by.
    #[error("no step: final value {final_value} equals initial value {initial}")]
    NoStep {
        /// Value before the step.
        initial: f64,
        /// Final value.
        final_value: f64,
    },
    /// The normalised response overflowed.
    #[error("normalisation by the step size overflowed at sample {0}")]
    IllConditioned(usize),
    /// An option is out of range.
    #[error("option {0} out of range")]
    BadOption(&'static str),
    /// The final value could not be estimated from the record.
    #[error(transparent)]
    SteadyState(#[from] SteadyStateError),
}

/// The peak of a step response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peak {
    /// `Mp`: the peak value, in the signal's unit (N for a force).
    pub value: f64,
    /// `tp`: when it is first attained, s after the step.
    pub time_s: f64,
    /// `100·(u_peak − 1)`, percent of the step size.
    pub overshoot_percent: f64,
}

/// All metrics of one step response (definitions in the module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepMetrics {
    /// Value before the step.
    pub initial_value: f64,
    /// Steady state `y_ss` used.
    pub final_value: f64,
    /// True if `y_ss` was given, false if estimated from the tail.
    pub final_value_known: bool,
    /// Last sample time, s after the step.
    pub record_end_s: f64,
    /// Reconstruction used.
    pub reconstruction: Reconstruction,
    /// `Mp` and `tp`.
    pub peak: Result<Peak, Unavailable>,
    /// `ts(5 %)`, s after the step.
    pub settling_5pct_s: Result<f64, Unavailable>,
    /// `ts(2 %)`, s after the step.
    pub settling_2pct_s: Result<f64, Unavailable>,
    /// `tr(10–90 %)`, s (a duration).
    pub rise_10_90_s: Result<f64, Unavailable>,
    /// `tr(0–100 %)`, s after the step.
    pub rise_0_100_s: Result<f64, Unavailable>,
    /// `t(90 %)`, s after the step.
    pub time_to_90pct_s: Result<f64, Unavailable>,
    /// `t_delay = t(50 %)`, s after the step.
    pub delay_50pct_s: Result<f64, Unavailable>,
}

/// A response normalised to `u = (y − y0)/(y_ss − y0)`.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalisedResponse<'a> {
    t_s: &'a [f64],
    u: Vec<f64>,
}

impl<'a> NormalisedResponse<'a> {
    /// Normalises `resp` by the final value `final_value`.
    pub fn new(
        resp: &'a SampledResponse,
        final_value: f64,
    ) -> Result<NormalisedResponse<'a>, MetricsError> {
        if !final_value.is_finite() {
            return Err(MetricsError::NonFiniteFinal(final_value));
        }
        let y0 = resp.initial();
        let d = final_value - y0;
        let scale = y0.abs().max(final_value.abs());
        if d == 0.0 || d.abs() <= 4.0 * f64::EPSILON * scale {
            return Err(MetricsError::NoStep {
                initial: y0,
                final_value,
            });
        }
        let mut u = Vec::with_capacity(resp.len());
        for (i, y) in resp.values().iter().enumerate() {
            let v = (y - y0) / d;
            if !v.is_finite() {
                return Err(MetricsError::IllConditioned(i));
            }
            u.push(v);
        }
        Ok(NormalisedResponse {
            t_s: resp.times_s(),
            u,
        })
    }

    /// The normalised samples.
    pub fn values(&self) -> &[f64] {
        &self.u
    }

    /// First time (s after the step) at which `u ≥ level`.
    pub fn first_crossing_s(&self, level: f64, recon: Reconstruction) -> Result<f64, Unavailable> {
        let Some(i) = self.u.iter().position(|&v| v >= level) else {
            return Err(Unavailable::NeverReached {
                level_fraction: level,
            });
        };
        if i == 0 || recon == Reconstruction::Hold {
            return Ok(self.t_s[i]);
        }
        let (u0, u1) = (self.u[i - 1], self.u[i]);
        let (t0, t1) = (self.t_s[i - 1], self.t_s[i]);
        // u0 < level ≤ u1, so u1 − u0 > 0.
        let f = ((level - u0) / (u1 - u0)).clamp(0.0, 1.0);
        Ok(t0 + f * (t1 - t0))
    }

    /// Settling time (s after the step) into the band `|u − 1| ≤ band`, confirmed by at
    /// least `min_settled_fraction` of the record in band.
    pub fn settling_time_s(
        &self,
        band: f64,
        recon: Reconstruction,
        min_settled_fraction: f64,
    ) -> Result<f64, Unavailable> {
        let n = self.u.len();
        let outside = |v: f64| (v - 1.0).abs() > band;
        let t_end = self.t_s[n - 1];
        let ts = match self.u.iter().rposition(|&v| outside(v)) {
            None => self.t_s[0],
            Some(m) if m == n - 1 => {
                return Err(Unavailable::NotSettled {
                    band_fraction: band,
                })
            }
            Some(m) => match recon {
                Reconstruction::Hold => self.t_s[m + 1],
                Reconstruction::Linear => {
                    let (u0, u1) = (self.u[m], self.u[m + 1]);
                    let edge = if u0 > 1.0 { 1.0 + band } else { 1.0 - band };
                    // u0 is outside the edge and u1 inside, so u1 − u0 ≠ 0.
                    let f = ((edge - u0) / (u1 - u0)).clamp(0.0, 1.0);
                    self.t_s[m] + f * (self.t_s[m + 1] - self.t_s[m])
                }
            },
        };
        let needed = min_settled_fraction * (t_end - self.t_s[0]);
        if t_end - ts < needed {
            return Err(Unavailable::SettlingUnconfirmed {
                band_fraction: band,
                entered_s: ts,
                record_end_s: t_end,
            });
        }
        Ok(ts)
    }

    /// Index and value of the first maximum of `u`.
    pub fn max(&self) -> (usize, f64) {
        let mut best = (0, self.u[0]);
        for (i, &v) in self.u.iter().enumerate() {
            if v > best.1 {
                best = (i, v);
            }
        }
        best
    }
}

fn check_options(o: &MetricsOptions) -> Result<(), MetricsError> {
    if !(o.overshoot_threshold.is_finite() && o.overshoot_threshold >= 0.0) {
        return Err(MetricsError::BadOption("overshoot_threshold"));
    }
    if !(o.convergence_band.is_finite() && o.convergence_band > 0.0) {
        return Err(MetricsError::BadOption("convergence_band"));
    }
    if !(o.min_settled_fraction >= 0.0 && o.min_settled_fraction < 1.0) {
        return Err(MetricsError::BadOption("min_settled_fraction"));
    }
    Ok(())
}

/// Computes every metric of `resp` (definitions in the module docs).
pub fn step_metrics(
    resp: &SampledResponse,
    final_value: FinalValue,
    opts: &MetricsOptions,
) -> Result<StepMetrics, MetricsError> {
    check_options(opts)?;
    let (yf, known) = match final_value {
        FinalValue::Known(v) => (v, true),
        FinalValue::FromTail(t) => (estimate_final_value(resp, &t)?, false),
    };
    let n = NormalisedResponse::new(resp, yf)?;
    let recon = opts.reconstruction;
    let u = n.values();
    let end_err = (u[u.len() - 1] - 1.0).abs();
    let (i_max, u_max) = n.max();
    let peak = if end_err > opts.convergence_band {
        Err(Unavailable::NotConverged {
            end_error_fraction: end_err,
            band: opts.convergence_band,
        })
    } else if u_max <= 1.0 + opts.overshoot_threshold {
        Err(Unavailable::NoOvershoot {
            peak_fraction: u_max,
        })
    } else {
        Ok(Peak {
            value: resp.values()[i_max],
            time_s: resp.times_s()[i_max],
            overshoot_percent: 100.0 * (u_max - 1.0),
        })
    };
    let t10 = n.first_crossing_s(0.1, recon);
    let t90 = n.first_crossing_s(0.9, recon);
    let rise_10_90_s = match (&t10, &t90) {
        (Ok(a), Ok(b)) => Ok((b - a).max(0.0)),
        (Err(e), _) | (_, Err(e)) => Err(e.clone()),
    };
    Ok(StepMetrics {
        initial_value: resp.initial(),
        final_value: yf,
        final_value_known: known,
        record_end_s: resp.end_s(),
        reconstruction: recon,
        peak,
        settling_5pct_s: n.settling_time_s(0.05, recon, opts.min_settled_fraction),
        settling_2pct_s: n.settling_time_s(0.02, recon, opts.min_settled_fraction),
        rise_10_90_s,
        rise_0_100_s: n.first_crossing_s(1.0, recon),
        time_to_90pct_s: t90,
        delay_50pct_s: n.first_crossing_s(0.5, recon),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transient::steady::TailOptions;
    use proptest::prelude::*;

    fn sampled(f: impl Fn(f64) -> f64, dt: f64, t_end: f64) -> SampledResponse {
        let n = (t_end / dt).round() as usize + 1;
        let y = (0..n).map(|i| f(i as f64 * dt)).collect();
        SampledResponse::uniform(0.0, dt, y, 0.0).unwrap()
    }

    fn linear() -> MetricsOptions {
        MetricsOptions {
            reconstruction: Reconstruction::Linear,
            ..MetricsOptions::default()
        }
    }

    /// Unit step response of ωn²/(s² + 2ζωn s + ωn²), 0 < ζ < 1.
    fn second_order(zeta: f64, wn: f64) -> impl Fn(f64) -> f64 {
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        move |t: f64| {
            1.0 - (-zeta * wn * t).exp()
                * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin())
        }
    }

    #[test]
    fn second_order_peak_matches_closed_form() {
        for &(zeta, wn) in &[(0.1, 1.0), (0.3, 2.0), (0.5, 10.0), (0.7, 3.0)] {
            let wd: f64 = wn * (1.0f64 - zeta * zeta).sqrt();
            let dt = 1e-4 / wn;
            let r = sampled(second_order(zeta, wn), dt, 40.0 / (zeta * wn));
            let m = step_metrics(&r, FinalValue::Known(1.0), &linear()).unwrap();
            let p = m.peak.unwrap();
            let mp = 1.0 + (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
            let tp = std::f64::consts::PI / wd;
            // The sampled peak is within one sample of tp; its value within O(dt²).
            assert!(
                (p.time_s - tp).abs() <= dt,
                "ζ={zeta}: tp {} vs {tp}",
                p.time_s
            );
            assert!(
                (p.value - mp).abs() < 1e-6,
                "ζ={zeta}: Mp {} vs {mp}",
                p.value
            );
            assert!((p.overshoot_percent - 100.0 * (mp - 1.0)).abs() < 1e-4);
            // 0-100 % rise time: (π − arccos ζ)/ωd.
            let tr = (std::f64::consts::PI - zeta.acos()) / wd;
            let ours = m.rise_0_100_s.unwrap();
            assert!((ours - tr).abs() < 1e-6, "ζ={zeta}: tr {ours} vs {tr}");
            // Settling: the last exit lies within half a period before the envelope's
            // entry into the band, ln(1/(p·√(1−ζ²)))/(ζωn).
            for (ts, band) in [(m.settling_5pct_s, 0.05), (m.settling_2pct_s, 0.02)] {
                let ts = ts.unwrap();
                let env = (1.0 / (band * (1.0 - zeta * zeta).sqrt())).ln() / (zeta * wn);
                assert!(ts <= env + dt && ts >= env - std::f64::consts::PI / wd);
            }
        }
    }

    #[test]
    fn first_order_matches_closed_form() {
        let tau = 0.7;
        let f = move |t: f64| 1.0 - (-t / tau).exp();
        let dt = 1e-4;
        let r = sampled(f, dt, 30.0 * tau);
        let m = step_metrics(&r, FinalValue::Known(1.0), &linear()).unwrap();
        let close = |a: Result<f64, Unavailable>, b: f64| (a.unwrap() - b).abs() < 1e-6;
        assert!(close(m.settling_5pct_s.clone(), tau * 20f64.ln()));
        assert!(close(m.settling_2pct_s.clone(), tau * 50f64.ln()));
        assert!(close(m.rise_10_90_s.clone(), tau * 9f64.ln()));
        assert!(close(m.time_to_90pct_s.clone(), tau * 10f64.ln()));
        assert!(close(m.delay_50pct_s.clone(), tau * 2f64.ln()));
        assert!(matches!(m.peak, Err(Unavailable::NoOvershoot { .. })));
        assert!(matches!(
            m.rise_0_100_s,
            Err(Unavailable::NeverReached { .. })
        ));
        // Hold: events at sample instants, at most one sample late.
        let h = step_metrics(&r, FinalValue::Known(1.0), &MetricsOptions::default()).unwrap();
        let ts = h.settling_2pct_s.unwrap();
        assert!(ts >= tau * 50f64.ln() && ts <= tau * 50f64.ln() + dt);
        // And the tail estimate agrees with the known final value.
        let e = step_metrics(
            &r,
            FinalValue::FromTail(TailOptions::default()),
            &MetricsOptions::default(),
        )
        .unwrap();
        assert!(!e.final_value_known);
        assert!((e.final_value - 1.0).abs() < 1e-9);
    }

    #[test]
    fn hold_events_are_sample_instants() {
        // 0, 0.3, 0.6, 1.2, 1.0, 1.0, ... at T = 0.01.
        let mut y = vec![0.0, 0.3, 0.6, 1.2];
        y.extend(std::iter::repeat_n(1.0, 100));
        let r = SampledResponse::uniform(0.0, 0.01, y, 0.0).unwrap();
        let m = step_metrics(&r, FinalValue::Known(1.0), &MetricsOptions::default()).unwrap();
        let p = m.peak.unwrap();
        assert_eq!(p.value, 1.2);
        assert!((p.time_s - 0.03).abs() < 1e-15);
        assert!((m.delay_50pct_s.unwrap() - 0.02).abs() < 1e-15);
        assert!((m.time_to_90pct_s.unwrap() - 0.03).abs() < 1e-15);
        assert!((m.settling_2pct_s.unwrap() - 0.04).abs() < 1e-15);
        assert!((m.rise_10_90_s.unwrap() - 0.02).abs() < 1e-15);
    }

    #[test]
    fn negative_step_mirrors_positive() {
        let f = second_order(0.3, 2.0);
        let dt = 1e-3;
        let pos = sampled(&f, dt, 30.0);
        let neg = sampled(|t| -f(t), dt, 30.0);
        let o = MetricsOptions::default();
        let a = step_metrics(&pos, FinalValue::Known(1.0), &o).unwrap();
        let b = step_metrics(&neg, FinalValue::Known(-1.0), &o).unwrap();
        assert_eq!(a.settling_2pct_s, b.settling_2pct_s);
        assert_eq!(
            a.peak.clone().unwrap().time_s,
            b.peak.clone().unwrap().time_s
        );
        assert_eq!(a.peak.unwrap().value, -b.peak.unwrap().value);
    }

    #[test]
    fn unstable_response_reports_reasons() {
        // Growing oscillation around 1.
        let r = sampled(|t| 1.0 - (0.2 * t).exp() * (3.0 * t).cos(), 0.01, 20.0);
        let m = step_metrics(&r, FinalValue::Known(1.0), &MetricsOptions::default()).unwrap();
        assert!(matches!(m.peak, Err(Unavailable::NotConverged { .. })));
        assert!(matches!(
            m.settling_2pct_s,
            Err(Unavailable::NotSettled { .. })
        ));
        // Crossings are causal facts and stay available.
        assert!(m.delay_50pct_s.is_ok());
        // Its final value cannot be estimated from the tail.
        assert!(matches!(
            step_metrics(
                &r,
                FinalValue::FromTail(TailOptions::default()),
                &MetricsOptions::default()
            ),
            Err(MetricsError::SteadyState(_))
        ));
    }

    #[test]
    fn too_short_record_is_unconfirmed() {
        // Enters the 2 % band only in the last 5 % of the record.
        let tau = 1.0;
        let end = tau * 50f64.ln() / 0.95;
        let r = sampled(|t| 1.0 - (-t / tau).exp(), 0.001, end);
        let m = step_metrics(&r, FinalValue::Known(1.0), &MetricsOptions::default()).unwrap();
        assert!(matches!(
            m.settling_2pct_s,
            Err(Unavailable::SettlingUnconfirmed { .. })
        ));
        assert!(m.settling_5pct_s.is_ok());
    }

    #[test]
    fn errors() {
        let r = SampledResponse::uniform(0.0, 0.01, vec![0.0, 1.0], 0.0).unwrap();
        let o = MetricsOptions::default();
        assert!(matches!(
            step_metrics(&r, FinalValue::Known(0.0), &o),
            Err(MetricsError::NoStep { .. })
        ));
        assert!(matches!(
            step_metrics(&r, FinalValue::Known(f64::NAN), &o),
            Err(MetricsError::NonFiniteFinal(_))
        ));
        assert!(matches!(
            step_metrics(&r, FinalValue::Known(1e-320), &o),
            Err(MetricsError::IllConditioned(1))
        ));
        let bad = MetricsOptions {
            min_settled_fraction: 1.0,
            ..o
        };
        assert!(matches!(
            step_metrics(&r, FinalValue::Known(1.0), &bad),
            Err(MetricsError::BadOption(_))
        ));
    }

    fn all_times(m: &StepMetrics) -> Vec<Result<f64, Unavailable>> {
        vec![
            m.peak.clone().map(|p| p.time_s),
            m.settling_5pct_s.clone(),
            m.settling_2pct_s.clone(),
            m.rise_10_90_s.clone(),
            m.rise_0_100_s.clone(),
            m.time_to_90pct_s.clone(),
            m.delay_50pct_s.clone(),
        ]
    }

    proptest! {
        /// Arbitrary finite responses: no panic, every value finite and inside the
        /// record, and the orderings the definitions imply.
        #[test]
        fn metrics_are_finite_and_ordered(
            y in prop::collection::vec(-10.0f64..10.0, 1..200),
            dt in 1e-4f64..1.0,
            yf in prop_oneof![-5.0f64..-0.01, 0.01f64..5.0],
            linear_rec in any::<bool>(),
        ) {
            let r = SampledResponse::uniform(0.0, dt, y, 0.0).unwrap();
            let o = MetricsOptions {
                reconstruction: if linear_rec { Reconstruction::Linear } else { Reconstruction::Hold },
                ..MetricsOptions::default()
            };
            let m = step_metrics(&r, FinalValue::Known(yf), &o).unwrap();
            for t in all_times(&m).into_iter().flatten() {
                prop_assert!(t.is_finite() && t >= 0.0 && t <= r.end_s() + 1e-12);
            }
            if let Ok(p) = m.peak {
                prop_assert!(p.value.is_finite() && p.overshoot_percent > 0.0);
            }
            if let (Ok(a), Ok(b)) = (&m.settling_5pct_s, &m.settling_2pct_s) {
                prop_assert!(b >= a);
            }
            if let (Ok(a), Ok(b)) = (&m.delay_50pct_s, &m.time_to_90pct_s) {
                prop_assert!(b >= a);
            }
        }

        /// Scaling the values by ±2^k (exact in floating point) changes no time, and
        /// scaling the times by 2^j scales every time exactly.
        #[test]
        fn invariant_under_exact_scaling(
            y in prop::collection::vec(-10.0f64..10.0, 2..100),
            yf in 0.01f64..5.0,
            k in -8i32..8,
            j in -4i32..4,
            flip in any::<bool>(),
        ) {
            let a = if flip { -(2f64.powi(k)) } else { 2f64.powi(k) };
            let s = 2f64.powi(j);
            let o = MetricsOptions::default();
            let r = SampledResponse::uniform(0.0, 0.01, y.clone(), 0.0).unwrap();
            let m = step_metrics(&r, FinalValue::Known(yf), &o).unwrap();
            let r2 = SampledResponse::uniform(0.0, 0.01 * s, y.iter().map(|v| a * v).collect(), 0.0).unwrap();
            let m2 = step_metrics(&r2, FinalValue::Known(a * yf), &o).unwrap();
            for (t1, t2) in all_times(&m).into_iter().zip(all_times(&m2)) {
                match (t1, t2) {
                    (Ok(x1), Ok(x2)) => prop_assert!((x1 * s - x2).abs() <= 1e-12 * x2.abs().max(1.0)),
                    (Err(_), Err(_)) => {}
                    (x1, x2) => prop_assert!(false, "{x1:?} vs {x2:?}"),
                }
            }
        }
    }
}
