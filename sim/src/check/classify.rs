//! Classifies an observed run as converging, diverging or undecided from fitted
//! growth rates of its deviation envelope, using only the data after the last change
//! of the human force.
//!
//! **Signal.** The deviation is the tick-to-tick change `|C[n] − C[n−1]|` of the VE
//! force on one axis. Every mode of the loop shows in it with its own growth rate ρ
//! per tick, except the modes at exactly z = 1, which it removes: those are the
//! bounded integrator modes that the characteristic polynomial cancels (see
//! `netloop::charpoly`) and that a real-time run excites whenever a held velocity
//! sample leaves a permanent position offset.
//!
//! **Window.** Only ticks from `input_settled_tick` on (the first tick after which
//! neither user's human force changes; see [`input_settled_tick`]) are used: before
//! it the loop is driven, and a numerical floor reached before the input began says
//! nothing about stability. A profile that never stops changing (ramp, sine) gives
//! no input-free window and the run is undecided. Fewer than [`MIN_WINDOW_TICKS`]
//! ticks after the input settled: undecided.
//!
//! **Envelope and fits.** The window is cut into blocks of `w` ticks (`w` =
//! max(1 % of the window, 2 ticks, one period of the predicted dominant oscillation
//! capped at 1/8 of the window)); the envelope is each block's maximum. Two
//! least-squares lines through `ln(envelope)` against time: the *full* fit over the
//! blocks from the first 10 % of the window on, and the *late* fit over the second
//! half of those blocks. Both stop at the first clamped tick and at the 1e-12 N
//! numerical floor. The evidence is the growth factor `exp(λ·span)` of the deciding
//! fit and its residual (RMS of `ln(envelope)` about the line).
//!
//! **Decision.**
//! - *Diverging* when the late fit grows by at least 2× (a growing mode dominates the
//!   end whatever the transient did), or when the force saturated while the late fit
//!   grows, or saturated before a fit was possible.
//! - *Converging* when the full fit decays by at least 2× **and** the late fit decays
//!   too (by at least √2): a full fit that decays while its second half does not is
//!   dominated by the transient and decides nothing. Also converging when the
//!   deviation fell from above the floor to the 1e-12 N floor inside the window.
//! - *Disturbance floor* (converging): a fast loop excited by real-time disturbances
//!   (held ticks, late data) ends on a stationary floor. Converging when the
//!   envelope's maximum over the window's last quarter is at most half its maximum
//!   over the first quarter and the fit over the window's second half (blocks of at
//!   least 1/20 of the window, so that sporadic kicks smooth out) shows no
//!   growth: under 1.25×, and not both above 1.05× and above two standard errors of
//!   the fit (a clean slow exponential is growth, a noisy flat floor is not).
//! - Otherwise *undecided*, with the length that would decide it.

use crate::netloop::config::ForceProfile;
use serde::{Deserialize, Serialize};

/// Fewest ticks after the last change of the human force that can decide a class.
pub const MIN_WINDOW_TICKS: usize = 40;

/// The numerical floor of the per-tick change, N.
pub const FLOOR_N: f64 = 1e-12;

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
    /// Fitted growth rate of the envelope of the deciding fit, 1/s (NaN if none).
    pub growth_rate_per_s: f64,
    /// Time span of the deciding fit, s.
    pub fit_span_s: f64,
    /// Growth factor of the envelope over the deciding fit, `exp(λ·span)` (< 1:
    /// decay; NaN if no fit).
    pub growth_factor: f64,
    /// RMS residual of `ln(envelope)` about the deciding fit (NaN if no fit).
    pub fit_residual: f64,
    /// First tick of the input-free window (the human forces constant from here on).
    pub window_start_tick: u64,
    /// Ticks in the input-free window.
    pub window_ticks: u64,
    /// Reference steady state of `C`, N (predicted, or the mean of the last 10 %).
    pub reference_n: f64,
    /// Explanation with the evidence.
    pub note: String,
}

/// Inputs of [`classify`].
#[derive(Debug, Clone, Copy)]
pub struct ClassifyInput<'a> {
    /// `C` per tick on one axis, N.
    pub c1: &'a [f64],
    /// Whether each tick was clamped (saturated).
    pub clamped: &'a [bool],
    /// Period T, s.
    pub period_s: f64,
    /// Predicted steady state of `C_1`, N, if known.
    pub steady_state_n: Option<f64>,
    /// Predicted dominant oscillation frequency, rad/s (sets the block length).
    pub dominant_freq_rad_s: f64,
    /// Predicted time constant, s (for the "run longer" note).
    pub predicted_time_constant_s: f64,
    /// First tick from which both human forces stay constant (None: never).
    pub input_settled_tick: Option<u64>,
}

/// First tick `s` with `R[n] = R[s]` for every `n ≥ s` (the last change of the
/// profile), or None when the profile never stops changing (ramp, sine).
pub fn profile_settled_tick(p: &ForceProfile) -> Option<u64> {
    match p {
        ForceProfile::Step {
            amplitude_n,
            start_tick,
        } => Some(if *amplitude_n == 0.0 { 0 } else { *start_tick }),
        ForceProfile::Ramp { slope_n_per_s, .. } if *slope_n_per_s == 0.0 => Some(0),
        ForceProfile::Ramp { .. } => None,
        ForceProfile::Sine { amplitude_n, .. } if *amplitude_n == 0.0 => Some(0),
        ForceProfile::Sine { .. } => None,
        ForceProfile::Samples(v) => Some(
            v.windows(2)
                .rposition(|w| w[0].to_bits() != w[1].to_bits())
                .map_or(0, |i| i as u64 + 1),
        ),
    }
}

/// The first tick after the last change of either user's human force.
pub fn input_settled_tick(profiles: &[ForceProfile; 2]) -> Option<u64> {
    let a = profile_settled_tick(&profiles[0])?;
    let b = profile_settled_tick(&profiles[1])?;
    Some(a.max(b))
}

/// A least-squares line: slope λ (1/s), span (s), RMS residual.
#[derive(Debug, Clone, Copy)]
struct Fit {
    lam: f64,
    span: f64,
    residual: f64,
    /// Standard error of `lam`, 1/s.
    lam_se: f64,
}

impl Fit {
    fn log_factor(&self) -> f64 {
        self.lam * self.span
    }
}

fn fit_line(ts: &[f64], ls: &[f64]) -> Option<Fit> {
    if ts.len() < 3 {
        return None;
    }
    let m = ts.len() as f64;
    let mt = ts.iter().sum::<f64>() / m;
    let ml = ls.iter().sum::<f64>() / m;
    let sxy: f64 = ts.iter().zip(ls).map(|(a, b)| (a - mt) * (b - ml)).sum();
    let sxx: f64 = ts.iter().map(|a| (a - mt) * (a - mt)).sum();
    let lam = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let res = ts
        .iter()
        .zip(ls)
        .map(|(t, l)| {
            let e = l - (ml + lam * (t - mt));
            e * e
        })
        .sum::<f64>()
        / m;
    let lam_se = if sxx > 0.0 {
        (res * m / (m - 2.0) / sxx).sqrt()
    } else {
        f64::INFINITY
    };
    Some(Fit {
        lam,
        span: ts[ts.len() - 1] - ts[0],
        residual: res.sqrt(),
        lam_se,
    })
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
    let s = inp.input_settled_tick.map(|s| s as usize);
    let mut out = Classification {
        observed: Observed::Undecided,
        growth_rate_per_s: f64::NAN,
        fit_span_s: 0.0,
        growth_factor: f64::NAN,
        fit_residual: f64::NAN,
        window_start_tick: s.unwrap_or(n) as u64,
        window_ticks: s.map_or(0, |s| n.saturating_sub(s)) as u64,
        reference_n: reference,
        note: String::new(),
    };
    let Some(s) = s else {
        out.note = "undecided: the human force never stops changing (ramp or sine), so \
                    no part of the run is free of input"
            .into();
        return out;
    };
    let m = n.saturating_sub(s);
    if m < MIN_WINDOW_TICKS {
        out.note = format!(
            "undecided: only {m} ticks after the last change of the human force at tick \
             {s} (at least {MIN_WINDOW_TICKS} needed)"
        );
        return out;
    }
    // The change at tick s includes the input's own step; from s + 1 on the loop is
    // input-free.
    let dev: Vec<f64> = (s..n)
        .map(|k| {
            if k == 0 {
                0.0
            } else {
                (inp.c1[k] - inp.c1[k - 1]).abs()
            }
        })
        .collect();
    let clamp_rel = inp.clamped[s.min(inp.clamped.len())..]
        .iter()
        .position(|&c| c)
        .unwrap_or(m)
        .min(m);
    let osc_ticks = if inp.dominant_freq_rad_s > 0.0 {
        (2.0 * std::f64::consts::PI / inp.dominant_freq_rad_s / t).ceil() as usize
    } else {
        0
    };
    let w = (m / 100).max(2).max(osc_ticks.min(m / 8).max(2));
    let first = m / 10;
    let end = clamp_rel;
    let (mut ts, mut ls) = (Vec::new(), Vec::new());
    let mut k = first;
    let mut floor_at = None;
    let mut above_floor = false;
    while k + w <= end {
        let env = dev[k..k + w].iter().copied().fold(0.0, f64::max);
        if env < FLOOR_N {
            floor_at = Some(s + k);
            break;
        }
        above_floor = true;
        ts.push((s + k + w / 2) as f64 * t);
        ls.push(env.ln());
        k += w;
    }
    let full = fit_line(&ts, &ls);
    let half = ts.len() / 2;
    let late = fit_line(&ts[half..], &ls[half..]);
    let set = |o: &mut Classification, f: Fit| {
        o.growth_rate_per_s = f.lam;
        o.fit_span_s = f.span;
        o.growth_factor = f.log_factor().exp();
        o.fit_residual = f.residual;
    };
    let ln2 = std::f64::consts::LN_2;
    let saturated = clamp_rel < m;
    if let Some(lf) = late {
        if lf.log_factor() >= ln2 || (saturated && lf.lam > 0.0) {
            set(&mut out, lf);
            out.observed = Observed::Diverging;
            out.note = format!(
                "envelope grows {:.3}x over the last {:.3} s at {:.3}/s (fit residual {:.3}){}",
                out.growth_factor,
                lf.span,
                lf.lam,
                lf.residual,
                if saturated {
                    format!("; force saturated at tick {}", s + clamp_rel)
                } else {
                    String::new()
                }
            );
            return out;
        }
    }
    if let (Some(ff), Some(lf)) = (full, late) {
        if ff.log_factor() <= -ln2 && lf.log_factor() <= -0.5 * ln2 {
            set(&mut out, ff);
            out.observed = Observed::Converging;
            out.note = format!(
                "envelope decays to {:.3e} of its start over {:.3} s at {:.3}/s (time \
                 constant {:.3} s, fit residual {:.3}; second half {:.3e})",
                out.growth_factor,
                ff.span,
                -ff.lam,
                -1.0 / ff.lam,
                ff.residual,
                lf.log_factor().exp()
            );
            return out;
        }
        if ff.log_factor() <= -ln2 {
            set(&mut out, lf);
            out.note = format!(
                "the full fit decays ({:.3e}) but its second half does not ({:.3}x): \
                 transient-dominated, ",
                ff.log_factor().exp(),
                lf.log_factor().exp()
            );
        }
    }
    if saturated && ts.len() < 6 {
        out.observed = Observed::Diverging;
        out.note = format!(
            "force saturated at tick {}, {} ticks after the input settled, before a fit \
             was possible",
            s + clamp_rel,
            clamp_rel
        );
        return out;
    }
    if let Some(fl) = floor_at {
        if above_floor || dev[..first.max(1)].iter().any(|&d| d >= FLOOR_N) {
            out.observed = Observed::Converging;
            out.growth_factor = 0.0;
            out.note = format!(
                "the per-tick change of C fell to the {FLOOR_N:e} N floor by tick {fl} \
                 (t = {:.3} s), {} ticks after the input settled",
                fl as f64 * t,
                fl - s
            );
            return out;
        }
        out.note = format!(
            "undecided: the per-tick change of C never rose above the {FLOOR_N:e} N floor \
             after tick {s}"
        );
        return out;
    }
    if let Some(c) = disturbance_floor(&dev, s, t, w, saturated) {
        let note = std::mem::take(&mut out.note);
        out.observed = Observed::Converging;
        out.growth_rate_per_s = c.0.lam;
        out.fit_span_s = c.0.span;
        out.growth_factor = c.0.log_factor().exp();
        out.fit_residual = c.0.residual;
        out.note = format!("{note}{}", c.1);
        return out;
    }
    let tau = inp.predicted_time_constant_s;
    let need = if tau.is_finite() && tau > 0.0 {
        (s as f64 * t + 3.0 * tau).max(2.0 * n as f64 * t)
    } else {
        2.0 * n as f64 * t
    };
    let prefix = std::mem::take(&mut out.note);
    if let (true, Some(lf)) = (out.growth_factor.is_nan(), late) {
        set(&mut out, lf);
    }
    out.note = format!(
        "undecided: {prefix}envelope changed by less than 2x over the input-free window \
         (ticks {s}..{n}, late growth factor {:.3}); run longer than {need:.1} s",
        out.growth_factor
    );
    out
}

/// The disturbance-floor rule of the module docs: the late fit and the note, or None.
fn disturbance_floor(
    dev: &[f64],
    s: usize,
    period_s: f64,
    w: usize,
    saturated: bool,
) -> Option<(Fit, String)> {
    let m = dev.len();
    if saturated {
        return None;
    }
    let mx = |r: std::ops::Range<usize>| dev[r].iter().copied().fold(0.0, f64::max);
    let (early, late) = (mx(0..m / 4), mx(m - m / 4..m));
    if late > 0.5 * early || late.is_nan() {
        return None;
    }
    // Sporadic disturbances leave blocks without a kick; blocks of at least 1/20 of
    // the window smooth the floor's envelope.
    let w = w.max(m / 20);
    let (mut ts, mut ls) = (Vec::new(), Vec::new());
    let mut k = m / 2;
    while k + w <= m {
        ts.push((s + k + w / 2) as f64 * period_s);
        ls.push(mx(k..k + w).max(1e-300).ln());
        k += w;
    }
    let f = fit_line(&ts, &ls)?;
    // Growth that is both above 5 % and significant (two standard errors) is not a
    // stationary floor, nor is any growth of 1.25x or more.
    let g = f.log_factor();
    if g >= 1.25f64.ln() || (g > 1.05f64.ln() && g > 2.0 * f.lam_se * f.span) {
        return None;
    }
    Some((
        f,
        format!(
            "transient over; the per-tick change of C fell from {early:.3e} N (first \
             quarter of the input-free window) to a stationary floor of {late:.3e} N \
             (last quarter; second half grows {:.3}x, no significant growth, fit residual {:.3})",
            f.log_factor().exp(),
            f.residual
        ),
    ))
}

#[cfg(test)]
#[path = "classify_tests.rs"]
mod tests;
