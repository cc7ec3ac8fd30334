//! Classifies an observed run as converging, diverging or undecided from a fitted
//! growth rate of its deviation envelope.
//!
//! Method: the deviation is the tick-to-tick change `|C_1[n] − C_1[n−1]|`. Every
//! mode of the loop shows in it with its own growth rate ρ per tick, except the modes
//! at exactly z = 1, which it removes: those are the bounded integrator modes that
//! the characteristic polynomial cancels (see `netloop::charpoly`) and that a
//! real-time run excites whenever a held velocity sample leaves a permanent position
//! offset, so `C_1` settles a few 1e-8 N away from the predicted steady state. A
//! deviation from the predicted `C1ss` would read that harmless drift as growth;
//! the change does not. The predicted steady state (or the mean of the last 10 %)
//! is still reported as `reference_n`. The run is cut into
//! windows of `w` ticks (`w` = max(1 % of the run, 2 ticks, one period of the
//! predicted dominant oscillation)); the envelope is each window's maximum. A
//! least-squares line through `ln(envelope)` against time over the windows from the
//! first 10 % on (stopping at the first clamped tick or at the 1e-12 N numerical
//! floor) gives the growth rate λ in 1/s. The envelope must change by at least a
//! factor of 2 over the fitted span (`|λ|·span ≥ ln 2`) for a decision.
//!
//! **Disturbance floor.** A fast loop (τ of a few ms at 1 kHz) has finished its
//! transient inside the first 10 %; what is left is the response to real-time
//! disturbances (held ticks, late data), a stationary floor whose fit is flat. Such a
//! run is still decided as converging when (a) the envelope's maximum over the last
//! quarter is at most half its maximum over the first quarter (which contains the
//! step), and (b) a fit over the last half shows no growth (`λ·span < ln 2 / 2`). The
//! note then gives the floor in N. A run that fits neither rule is **undecided** and
//! the note says how long a run would decide it (3 predicted time constants).

use serde::{Deserialize, Serialize};

/// Observed behaviour of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Observed {
    /// The deviation envelope decays.
    Converging,
    /// The deviation envelope grows (or the force saturated while growing).
    Diverging,
    /// Not enough change to tell.
    Undecided,
}

impl std::fmt::Display for Observed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Observed::Converging => "converging",
            Observed::Diverging => "diverging",
            Observed::Undecided => "undecided",
        })
    }
}

/// The classification with its evidence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Classification {
    /// The class.
    pub observed: Observed,
    /// Fitted growth rate of the envelope, 1/s (NaN if too few windows).
    pub growth_rate_per_s: f64,
    /// Time span of the fit, s.
    pub fit_span_s: f64,
    /// Reference the deviation was taken from, N.
    pub reference_n: f64,
    /// Explanation (e.g. "undecided: run longer than 60 s").
    pub note: String,
}

/// Inputs of [`classify`].
#[derive(Debug, Clone, Copy)]
pub struct ClassifyInput<'a> {
    /// `C_1` per tick, N.
    pub c1: &'a [f64],
    /// Whether each tick was clamped (saturated).
    pub clamped: &'a [bool],
    /// Period T, s.
    pub period_s: f64,
    /// Predicted steady state of `C_1`, N, if known.
    pub steady_state_n: Option<f64>,
    /// Predicted dominant oscillation frequency, rad/s.
    pub dominant_freq_rad_s: f64,
    /// Predicted time constant, s (for the "run longer" note).
    pub predicted_time_constant_s: f64,
}

/// Classifies a run (see module docs).
pub fn classify(inp: ClassifyInput<'_>) -> Classification {
    let n = inp.c1.len();
    let t = inp.period_s;
    let reference = inp.steady_state_n.unwrap_or_else(|| {
        let tail = &inp.c1[n - (n / 10).max(1).min(n)..];
        if tail.is_empty() {
            0.0
        } else {
            tail.iter().sum::<f64>() / tail.len() as f64
        }
    });
    let undecided = |note: String, lam: f64, span: f64| Classification {
        observed: Observed::Undecided,
        growth_rate_per_s: lam,
        fit_span_s: span,
        reference_n: reference,
        note,
    };
    if n < 20 {
        return undecided(format!("undecided: only {n} ticks"), f64::NAN, 0.0);
    }
    // Tick 0 has no predecessor: its change is taken as 0, not as |C_1[0]|.
    let dev: Vec<f64> = std::iter::once(0.0)
        .chain(inp.c1.windows(2).map(|p| (p[1] - p[0]).abs()))
        .collect();
    let clamp_at = inp.clamped.iter().position(|&c| c).unwrap_or(n);
    let osc_ticks = if inp.dominant_freq_rad_s > 0.0 {
        (2.0 * std::f64::consts::PI / inp.dominant_freq_rad_s / t).ceil() as usize
    } else {
        0
    };
    let w = (n / 100).max(2).max(osc_ticks.min(n / 8).max(2));
    let start = n / 10;
    let mut ts = Vec::new();
    let mut ls = Vec::new();
    let mut k = start;
    let mut floor_hit = false;
    while k + w <= n.min(clamp_at.max(start + 2 * w).min(n)) {
        let env = dev[k..k + w].iter().copied().fold(0.0, f64::max);
        if env < 1e-12 {
            floor_hit = true;
            break;
        }
        ts.push((k + w / 2) as f64 * t);
        ls.push(env.ln());
        k += w;
    }
    let run_longer = |lam: f64, span: f64| {
        let tau = inp.predicted_time_constant_s;
        let need = if tau.is_finite() && tau > 0.0 {
            (3.0 * tau).max(2.0 * n as f64 * t)
        } else {
            2.0 * n as f64 * t
        };
        undecided(
            format!("undecided: envelope changed by less than 2x; run longer than {need:.1} s"),
            lam,
            span,
        )
    };
    if ts.len() < 3 {
        // Saturated almost at once: diverging if the force hit the limit early.
        if clamp_at < n {
            return Classification {
                observed: Observed::Diverging,
                growth_rate_per_s: f64::NAN,
                fit_span_s: 0.0,
                reference_n: reference,
                note: format!("force saturated at tick {clamp_at} before a fit was possible"),
            };
        }
        if floor_hit {
            return Classification {
                observed: Observed::Converging,
                growth_rate_per_s: f64::NEG_INFINITY,
                fit_span_s: 0.0,
                reference_n: reference,
                note: format!(
                    "the per-tick change of C_1 reached the 1e-12 N floor by t = {:.3} s",
                    k as f64 * t
                ),
            };
        }
        if let Some(c) = disturbance_floor(&dev, t, reference, w, clamp_at, f64::NAN, 0.0) {
            return c;
        }
        return run_longer(f64::NAN, 0.0);
    }
    let (lam, span) = fit_line(&ts, &ls);
    if lam * span >= std::f64::consts::LN_2 || (clamp_at < n && lam > 0.0) {
        Classification {
            observed: Observed::Diverging,
            growth_rate_per_s: lam,
            fit_span_s: span,
            reference_n: reference,
            note: if clamp_at < n {
                format!("envelope grows at {lam:.3}/s; force saturated at tick {clamp_at}")
            } else {
                format!("envelope grows at {lam:.3}/s")
            },
        }
    } else if -lam * span >= std::f64::consts::LN_2 {
        Classification {
            observed: Observed::Converging,
            growth_rate_per_s: lam,
            fit_span_s: span,
            reference_n: reference,
            note: format!(
                "envelope decays at {:.3}/s (time constant {:.3} s)",
                -lam,
                -1.0 / lam
            ),
        }
    } else if let Some(c) = disturbance_floor(&dev, t, reference, w, clamp_at, lam, span) {
        c
    } else {
        run_longer(lam, span)
    }
}

/// Least-squares slope of `ls` against `ts` and the time span covered.
fn fit_line(ts: &[f64], ls: &[f64]) -> (f64, f64) {
    let m = ts.len() as f64;
    let mt = ts.iter().sum::<f64>() / m;
    let ml = ls.iter().sum::<f64>() / m;
    let sxy: f64 = ts.iter().zip(ls).map(|(a, b)| (a - mt) * (b - ml)).sum();
    let sxx: f64 = ts.iter().map(|a| (a - mt) * (a - mt)).sum();
    let lam = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (lam, ts[ts.len() - 1] - ts[0])
}

/// The disturbance-floor rule of the module docs, or None when it does not apply.
fn disturbance_floor(
    dev_all: &[f64],
    period_s: f64,
    reference: f64,
    w: usize,
    clamp_at: usize,
    lam: f64,
    span: f64,
) -> Option<Classification> {
    let n = dev_all.len();
    if clamp_at < n {
        return None;
    }
    let dev = |r: std::ops::Range<usize>| dev_all[r].iter().copied().fold(0.0, f64::max);
    let (early, late) = (dev(0..n / 4), dev(n - n / 4..n));
    if late > 0.5 * early || late.is_nan() {
        return None;
    }
    let (mut ts, mut ls) = (Vec::new(), Vec::new());
    let mut k = n / 2;
    while k + w <= n {
        let env = dev(k..k + w).max(1e-300);
        ts.push((k + w / 2) as f64 * period_s);
        ls.push(env.ln());
        k += w;
    }
    if ts.len() < 3 {
        return None;
    }
    let (lam_late, span_late) = fit_line(&ts, &ls);
    if lam_late * span_late >= 0.5 * std::f64::consts::LN_2 {
        return None;
    }
    Some(Classification {
        observed: Observed::Converging,
        growth_rate_per_s: lam,
        fit_span_s: span,
        reference_n: reference,
        note: format!(
            "transient over; the per-tick change of C_1 fell from {early:.3e} N (first \
             quarter) to a stationary floor of {late:.3e} N (last quarter, no growth: \
             {lam_late:.3}/s)"
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input<'a>(c1: &'a [f64], cl: &'a [bool], tau: f64) -> ClassifyInput<'a> {
        ClassifyInput {
            c1,
            clamped: cl,
            period_s: 0.01,
            steady_state_n: Some(1.0),
            dominant_freq_rad_s: 3.0,
            predicted_time_constant_s: tau,
        }
    }

    #[test]
    fn decaying_oscillation_converges() {
        let c: Vec<f64> = (0..2000)
            .map(|n| 1.0 + (-0.5 * n as f64 * 0.01).exp() * (3.0 * n as f64 * 0.01).cos())
            .collect();
        let cl = vec![false; c.len()];
        let r = classify(input(&c, &cl, 2.0));
        assert_eq!(r.observed, Observed::Converging, "{r:?}");
        assert!((r.growth_rate_per_s + 0.5).abs() < 0.1, "{r:?}");
    }

    #[test]
    fn growing_oscillation_diverges() {
        let c: Vec<f64> = (0..1000)
            .map(|n| 1.0 + 1e-3 * (0.8 * n as f64 * 0.01).exp() * (3.0 * n as f64 * 0.01).sin())
            .collect();
        let cl = vec![false; c.len()];
        let r = classify(input(&c, &cl, 1.25));
        assert_eq!(r.observed, Observed::Diverging, "{r:?}");
    }

    #[test]
    fn slow_decay_is_undecided_with_advice() {
        let c: Vec<f64> = (0..500)
            .map(|n| 1.0 + (-0.05 * n as f64 * 0.01).exp() * (3.0 * n as f64 * 0.01).cos())
            .collect();
        let cl = vec![false; c.len()];
        let r = classify(input(&c, &cl, 20.0));
        assert_eq!(r.observed, Observed::Undecided, "{r:?}");
        assert!(r.note.contains("run longer than 60.0 s"), "{}", r.note);
    }

    /// A fast transient followed by a stationary disturbance floor (held ticks in a
    /// real-time run) converges; the same floor growing slowly does not.
    #[test]
    fn disturbance_floor_after_fast_transient() {
        let floor = |n: usize| 1e-4 * ((n * 7919 % 101) as f64 / 101.0 - 0.5);
        let c: Vec<f64> = (0..5000)
            .map(|n| 1.0 - (-(n as f64) / 12.0).exp() + floor(n))
            .collect();
        let cl = vec![false; c.len()];
        let mut i = input(&c, &cl, 0.012);
        i.period_s = 0.001;
        let r = classify(i);
        assert_eq!(r.observed, Observed::Converging, "{r:?}");
        assert!(r.note.contains("floor"), "{}", r.note);
        let g: Vec<f64> = (0..5000)
            .map(|n| 1.0 - (-(n as f64) / 12.0).exp() + floor(n) * (n as f64 / 1000.0).exp())
            .collect();
        let mut i = input(&g, &cl, 0.012);
        i.period_s = 0.001;
        let r = classify(i);
        assert_ne!(r.observed, Observed::Converging, "{r:?}");
    }
}
