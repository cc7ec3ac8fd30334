//! Classifies an observed run as converging, diverging or undecided from a fitted
//! growth rate of its deviation envelope.
//!
//! Method: the deviation is `|C_1[n] − C1ss|` (the predicted steady state, or the
//! mean of the last 10 % of the run when none is known). The run is cut into
//! windows of `w` ticks (`w` = max(1 % of the run, 2 ticks, one period of the
//! predicted dominant oscillation)); the envelope is each window's maximum. A
//! least-squares line through `ln(envelope)` against time over the windows from the
//! first 10 % on (stopping at the first clamped tick or at the 1e-12 N numerical
//! floor) gives the growth rate λ in 1/s. The envelope must change by at least a
//! factor of 2 over the fitted span (`|λ|·span ≥ ln 2`) for a decision; otherwise the
//! run is **undecided** and the note says how long a run would decide it
//! (3 predicted time constants).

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
    while k + w <= n.min(clamp_at.max(start + 2 * w).min(n)) {
        let env = inp.c1[k..k + w]
            .iter()
            .map(|c| (c - reference).abs())
            .fold(0.0, f64::max);
        if env < 1e-12 {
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
        if ts.is_empty() && start < n {
            return Classification {
                observed: Observed::Converging,
                growth_rate_per_s: f64::NEG_INFINITY,
                fit_span_s: 0.0,
                reference_n: reference,
                note: "deviation reached the 1e-12 N floor".into(),
            };
        }
        return run_longer(f64::NAN, 0.0);
    }
    let m = ts.len() as f64;
    let mt = ts.iter().sum::<f64>() / m;
    let ml = ls.iter().sum::<f64>() / m;
    let sxy: f64 = ts.iter().zip(&ls).map(|(a, b)| (a - mt) * (b - ml)).sum();
    let sxx: f64 = ts.iter().map(|a| (a - mt) * (a - mt)).sum();
    let lam = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let span = ts[ts.len() - 1] - ts[0];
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
    } else {
        run_longer(lam, span)
    }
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
}
