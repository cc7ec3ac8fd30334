//! The observed rate against the realized one, with a stated tolerance.
//!
//! The realized rate ρ_r ([`super::realized`]) is the slowest-decaying (or fastest
//! growing) mode of the loop that ran, in the modes C can see. The observed rate
//! ρ_o is the deciding fit's `exp(λ·T)` ([`super::classify`]): the log-slope of
//! the envelope of the per-tick change of C. An envelope that is a sum of the loop's
//! modes decays no slower than its slowest mode, and grows no faster than its
//! fastest-growing one; it decays *faster* when a faster mode dominates the window
//! (the slowest mode barely excited, or a blend, as at k = 30, be = 14.8, where the
//! 0.999330 and 0.990017 modes mix). So the sound test is one-sided, on the rates
//! σ = ln ρ per tick:
//!
//! - **consistent** when `σ_o ≤ σ_r + RATE_TOL·|σ_r|`: the recording decays at least
//!   (1 − RATE_TOL)× as fast as the loop that ran allows (stable), or grows at most
//!   (1 + RATE_TOL)× as fast (unstable). A recording that decays slower than any mode
//!   of the replayed loop is not that loop: a disagreement.
//! - **matches** when also `|σ_o/σ_r − 1| ≤ RATE_TOL`: the fit found the slowest mode.
//!   Reported, not judged by: a faster observed decay is no contradiction.
//!
//! Only an exact realized rate (a time-invariant schedule: lockstep, no jitter) is
//! held to this; on a time-varying schedule the realized rate is an estimate.
//! RATE_TOL = 10 %: the block-maximum envelope of an oscillating mode and the fit's
//! window put a few per cent of slack on σ_o (measured on the lockstep corpus,
//! `docs/experiments.md`, "three rates"); 10 % is that slack with a margin, and far
//! below the 50× slower decay of the loaded real-time run that motivated the rule.

use serde::{Deserialize, Serialize};

/// Relative tolerance on the per-tick rate σ = ln ρ.
pub const RATE_TOL: f64 = 0.10;

/// Realized ρ within this distance of 1 gives no rate to compare with.
pub const MARGINAL_RHO_TOL: f64 = 1e-6;

/// The observed rate held against the realized one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RateCheck {
    /// σ_o / σ_r: 1 when the fit found the slowest mode; above 1 (stable) when the
    /// recording decays faster; below 1 − RATE_TOL (stable) when slower than the loop
    /// that ran can.
    pub ratio: f64,
    /// The tolerance applied ([`RATE_TOL`]).
    pub tolerance: f64,
    /// σ_o ≤ σ_r + tolerance·|σ_r| (see the module docs).
    pub consistent: bool,
    /// |σ_o/σ_r − 1| ≤ tolerance.
    pub matches: bool,
}

/// Holds the observed per-tick rate against the realized one; None when either is
/// missing, not finite or not positive, or ρ_r is within [`MARGINAL_RHO_TOL`] of 1.
pub fn rate_check(realized_rho: Option<f64>, observed_rho: Option<f64>) -> Option<RateCheck> {
    let r = realized_rho.filter(|r| r.is_finite() && *r > 0.0)?;
    let o = observed_rho.filter(|o| o.is_finite() && *o > 0.0)?;
    if (r - 1.0).abs() <= MARGINAL_RHO_TOL {
        return None;
    }
    let (sr, so) = (r.ln(), o.ln());
    let ratio = so / sr;
    Some(RateCheck {
        ratio,
        tolerance: RATE_TOL,
        consistent: so <= sr + RATE_TOL * sr.abs(),
        matches: (ratio - 1.0).abs() <= RATE_TOL,
    })
}

/// The shortest fit over which the observed rate may be held against the realized
/// one, s: half the oscillation period `π/ω` of the realized dominant mode (0 for a
/// real mode, or no frequency known).
///
/// Why: the classifier's envelope is the block maximum of `|ΔC|`, and for a mode
/// `e^{−σt}·cos(ωt + φ)` its log-slope is `−σ − ω·tan(ωt + φ)`, not `−σ`: flat at a
/// lobe's peak, steep just before a zero crossing. Over half a period or more the phase
/// term averages out between lobes; over a shorter fit its share is set by where the
/// window falls, and the fit reads the phase as a rate. Measured on `hapticnet run
/// --scheme wave --mode lockstep --duration 5` (d = 1): the realized mode is
/// 0.97483/tick at 5.56 rad/s (half period 0.565 s), it falls from the 10 % skip to
/// the 1e-12 N floor in 0.4 s, and the fit through those 9 blocks, which start on a
/// lobe, read 0.97915/tick (ratio of logs 0.827, residual 0.47): a converging run, as
/// predicted, that the rate test called a disagreement. The 2 s and 3 s runs of the
/// same loop fit 0.74 s and 0.63 s and match (0.981, 0.942). A fit shorter than this
/// decides the class, not the rate, as one that saturation cut short does.
pub fn min_rate_span_s(freq_rad_s: f64) -> f64 {
    if freq_rad_s.is_finite() && freq_rad_s > 0.0 {
        std::f64::consts::PI / freq_rad_s
    } else {
        0.0
    }
}

/// The half period [`min_rate_span_s`] that the deciding fit of `observed` falls
/// short of, when the realized rate is exact (time-invariant) and the class was
/// decided by a fitted rate; None when the rate may be held (long enough, a real
/// mode, no fit, or an estimated realized rate).
pub fn fit_short_of_half_period(
    realized: &super::RealizedRate,
    observed: &super::Classification,
) -> Option<f64> {
    let need = min_rate_span_s(realized.freq_rad_s);
    (realized.time_invariant
        && observed.growth_rate_per_s.is_finite()
        && observed.fit_span_s < need)
        .then_some(need)
}

/// Whether an observed rate may be held against the realized one at all: only when
/// the force never saturated in the input-free window `[start, start + ticks)` that
/// the class is decided on. The classifier's fits stop at the first clamped tick
/// (`classify`), so a saturation inside the window cuts the fit short, to the stretch
/// before the clamp: early in the response, where the decaying modes still shape the
/// envelope, and a mixture of modes can grow faster than the slowest one for a
/// while. Measured on the flagship: at be = 15.4, d = 1 the force saturated at tick
/// 185 of 830, the late fit covered about ticks 137–185 and read 1.01363/tick against
/// the slowest mode's 1.01212 (ratio of logs 1.12), which the tolerance called
/// inconsistent; 3 of the flagship's 63 runs disagreed that way. The same loop with
/// 100× smaller inputs saturates at tick 567, its fit spans 2.3 s and reads
/// 1.01211/tick. A fit that saturation cut short decides the class, not the rate.
/// Returns the first clamped tick in the window, if any (None: the rate may be
/// judged).
pub fn saturated_in_window(clamped: &[bool], start: u64, ticks: u64) -> Option<u64> {
    let a = usize::try_from(start)
        .unwrap_or(usize::MAX)
        .min(clamped.len());
    let b = usize::try_from(start.saturating_add(ticks))
        .unwrap_or(usize::MAX)
        .min(clamped.len());
    clamped[a..b]
        .iter()
        .position(|&c| c)
        .map(|i| (a + i) as u64)
}

impl RateCheck {
    /// One phrase for the check's summary.
    pub fn describe(&self) -> String {
        let what = if self.matches {
            "matches the realized rate"
        } else if self.consistent {
            "faster than the realized rate (a faster mode dominates the fit window)"
        } else {
            "NOT consistent with the loop that ran: slower decay or faster growth than its slowest mode allows"
        };
        format!(
            "observed/realized rate ratio {:.3} (tolerance {:.0} %): {what}",
            self.ratio,
            self.tolerance * 100.0
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_matching_rate_is_consistent_and_matches() {
        let c = rate_check(Some(0.99), Some(0.99f64.powf(1.05))).unwrap();
        assert!(c.consistent && c.matches, "{c:?}");
        assert!((c.ratio - 1.05).abs() < 1e-12);
        let c = rate_check(Some(1.01), Some(1.01f64.powf(0.95))).unwrap();
        assert!(c.consistent && c.matches, "{c:?}");
    }

    #[test]
    fn a_slower_decay_than_the_loop_allows_is_inconsistent() {
        // The loaded real-time run: 50x slower decay than predicted.
        let c = rate_check(Some(0.9146), Some(0.9146f64.powf(0.02))).unwrap();
        assert!(!c.consistent && !c.matches, "{c:?}");
        // Just outside the tolerance.
        let c = rate_check(Some(0.99), Some(0.99f64.powf(0.89))).unwrap();
        assert!(!c.consistent, "{c:?}");
        // Growth faster than the realized top rate.
        let c = rate_check(Some(1.01), Some(1.01f64.powf(1.2))).unwrap();
        assert!(!c.consistent, "{c:?}");
    }

    #[test]
    fn a_faster_decay_is_consistent_but_does_not_match() {
        let c = rate_check(Some(0.999330), Some(0.998756)).unwrap();
        assert!(c.consistent && !c.matches, "{c:?}");
        assert!(c.ratio > 1.5);
    }

    #[test]
    fn only_a_clamp_inside_the_input_free_window_stops_the_rate_from_being_judged() {
        let mut c = vec![false; 1000];
        assert_eq!(saturated_in_window(&c, 300, 700), None);
        // A clamp before the window (during the input's transient) does not count ...
        c[100] = true;
        assert_eq!(saturated_in_window(&c, 300, 700), None);
        // ... one inside it does, and the first one is named.
        c[650] = true;
        c[900] = true;
        assert_eq!(saturated_in_window(&c, 300, 700), Some(650));
        // A window past the recording, or an empty one, has nothing clamped.
        assert_eq!(saturated_in_window(&c, 2000, 10), None);
        assert_eq!(saturated_in_window(&c, 650, 0), None);
        assert_eq!(saturated_in_window(&c, u64::MAX, u64::MAX), None);
    }

    #[test]
    fn the_rate_needs_half_a_period_of_an_oscillating_mode_and_nothing_of_a_real_one() {
        assert!((min_rate_span_s(5.56) - std::f64::consts::PI / 5.56).abs() < 1e-15);
        // The wave run of the docs: 0.4 s of fit is short of 0.565 s; 0.63 s is not.
        assert!(0.4 < min_rate_span_s(5.56) && 0.63 >= min_rate_span_s(5.56));
        // A real mode (or no frequency) never makes a fit too short.
        for f in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(min_rate_span_s(f), 0.0, "{f}");
        }
        // Nyquist (a negative real mode): one tick of T = 1 ms.
        assert!((min_rate_span_s(std::f64::consts::PI / 1e-3) - 1e-3).abs() < 1e-15);
    }

    #[test]
    fn nothing_to_compare_gives_none() {
        assert_eq!(rate_check(None, Some(0.9)), None);
        assert_eq!(rate_check(Some(0.9), None), None);
        assert_eq!(rate_check(Some(1.0 + 1e-7), Some(0.9)), None);
        assert_eq!(rate_check(Some(f64::NAN), Some(0.9)), None);
        assert_eq!(rate_check(Some(0.9), Some(0.0)), None);
    }
}
