//! Responses of the two-user loop, run by the same per-tick code as the networked
//! system ([`crate::netloop::LoopState`]).
//!
//! **"The response of system 1".** Chapter 5 says "system 1 represents the reflected
//! system feedback to user 1", and (4-13)/(4-29) call `C_1`, the force reflected by
//! the VE to user 1, "the output of the system"; Tables 5-x print `Mp` in N. So the
//! response of system 1 is `C_1[n]` in N, the force applied to user 1 over tick n
//! (held, (4-13)). Sample n is at `t = (n − n_step)·T` after the step, where `n_step`
//! is the first tick of user 1's step force.

use super::response::{ResponseError, SampledResponse};
use crate::netloop::config::{ConfigError, ForceProfile, LoopConfig};
use crate::netloop::LoopState;
use crate::predict::Prediction;

/// The responses are simulated for this many time constants of the slowest decaying
/// closed-loop mode: its amplitude is then e^-15 ≈ 3e-7 of its initial value, far
/// below the 2 % band, so a settling time read from the record cannot be overturned
/// by that mode later.
pub const HORIZON_TIME_CONSTANTS: f64 = 15.0;
/// Shortest horizon, ticks.
pub const MIN_HORIZON_TICKS: u64 = 2_000;
/// Longest horizon, ticks (memory bound: one f64 per tick).
pub const MAX_HORIZON_TICKS: u64 = 1_000_000;

/// Why a loop response could not be produced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoopResponseError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// User 1's force is not a step.
    #[error("user 1's force profile is not a step")]
    NotAStep,
    /// A simulated value was not finite (a diverging loop overflowed).
    #[error(transparent)]
    Response(#[from] ResponseError),
    /// The record is empty (zero ticks after the step).
    #[error("no ticks after the step")]
    NoTicks,
}

fn first_axis(cfg: &LoopConfig) -> usize {
    cfg.axes.iter().position(|&a| a).unwrap_or(0)
}

/// Both users' VE forces `[C_1[n], C_2[n]]` in N on the first active axis, for ticks
/// `0..ticks` of `cfg` run from rest.
pub fn reflected_forces_n(
    cfg: &LoopConfig,
    ticks: u64,
) -> Result<[Vec<f64>; 2], LoopResponseError> {
    let a = first_axis(cfg);
    let mut s = LoopState::new(cfg)?;
    let mut c = [
        Vec::with_capacity(ticks as usize),
        Vec::with_capacity(ticks as usize),
    ];
    for _ in 0..ticks {
        let o = s.step();
        c[0].push(o.user1.c[a]);
        c[1].push(o.user2.c[a]);
    }
    Ok(c)
}

/// Runs `cfg` from rest for `ticks` ticks and returns `C_1` on the first active axis
/// from user 1's step on (times in s after the step). The initial value is `C_1` just
/// before the step (0 from rest). Diverging values that overflow are an error.
pub fn c1_step_response(
    cfg: &LoopConfig,
    ticks: u64,
) -> Result<SampledResponse, LoopResponseError> {
    let ForceProfile::Step { start_tick, .. } = cfg.profiles[0] else {
        return Err(LoopResponseError::NotAStep);
    };
    if ticks <= start_tick {
        return Err(LoopResponseError::NoTicks);
    }
    let [mut c1, _] = reflected_forces_n(cfg, ticks)?;
    let s = start_tick as usize;
    let initial = if s > 0 { c1[s - 1] } else { 0.0 };
    let y = c1.split_off(s);
    Ok(SampledResponse::uniform(0.0, cfg.period_s, y, initial)?)
}

/// The record length for a prediction: [`HORIZON_TIME_CONSTANTS`] time constants of
/// the slowest *decaying* pole (modulus < 1 − 1e-9; poles at z = 1 are the constant
/// modes of a marginal loop and do not decay), clamped to
/// [`MIN_HORIZON_TICKS`]..=[`MAX_HORIZON_TICKS`]. A loop with a pole outside the
/// unit circle gets [`MIN_HORIZON_TICKS`]: enough to show the divergence.
pub fn horizon_ticks(pred: &Prediction, period_s: f64) -> u64 {
    let moduli: Vec<f64> = pred
        .roots
        .iter()
        .map(|r| (r[0] * r[0] + r[1] * r[1]).sqrt())
        .collect();
    if moduli.iter().any(|&m| m > 1.0 + 1e-9) {
        return MIN_HORIZON_TICKS;
    }
    let slowest = moduli
        .iter()
        .copied()
        .filter(|&m| m < 1.0 - 1e-9)
        .fold(0.0, f64::max);
    if slowest <= 0.0 {
        return MIN_HORIZON_TICKS;
    }
    let tau_s = period_s / slowest.ln().abs();
    let ticks = (HORIZON_TIME_CONSTANTS * tau_s / period_s).ceil();
    if ticks.is_finite() {
        (ticks as u64).clamp(MIN_HORIZON_TICKS, MAX_HORIZON_TICKS)
    } else {
        MAX_HORIZON_TICKS
    }
}

/// Steady-state ramp error of user 1, `lim (R_1 − C_1)` in N, when user 1 pushes with a
/// ramp of `slope_n_per_s` and user 2 with the opposite ramp (the inputs of (4-58)),
/// from the loop run for `ticks` ticks with `cfg`'s [`ForceHold`](crate::netloop::ForceHold)
/// (held per tick, or the continuous ramp). `Ok(None)` if the error has not converged:
/// over the last 10 % of the record it moves by more than 1e-6·(1 + |error|) N.
pub fn ramp_error_n(
    cfg: &LoopConfig,
    slope_n_per_s: f64,
    ticks: u64,
) -> Result<Option<f64>, LoopResponseError> {
    Ok(ramp_tail(cfg, slope_n_per_s, ticks)?.error_n)
}

/// What the tail of the opposite-ramps run shows ([`ramp_tail`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RampTail {
    /// The converged error `R_1 − C_1`, N ([`ramp_error_n`]); None if it still moves.
    pub error_n: Option<f64>,
    /// (4-61)'s `DC(∞)`: `C_1`'s slope over `R_1`'s, `(C_1[n] − C_1[n−1])/(T·slope)`
    /// at the last tick, accepted when it moves by at most 1e-6 over the last 10 % of
    /// the record (None otherwise). 1 exactly when the error converges; under the
    /// continuous ramp it is not 1 (the error drifts by `(1 − DC(∞))·slope` N/s).
    pub dc_slope_ratio: Option<f64>,
}

/// Runs the opposite ramps of (4-58) (`slope_n_per_s` for user 1, its negative for
/// user 2, from tick 0) for `ticks` ticks and reads the error and `C_1`'s slope off
/// the last 10 % of the record.
pub fn ramp_tail(
    cfg: &LoopConfig,
    slope_n_per_s: f64,
    ticks: u64,
) -> Result<RampTail, LoopResponseError> {
    if ticks < 20 {
        return Err(LoopResponseError::NoTicks);
    }
    let mut c = cfg.clone();
    c.profiles = [
        ForceProfile::Ramp {
            slope_n_per_s,
            start_tick: 0,
        },
        ForceProfile::Ramp {
            slope_n_per_s: -slope_n_per_s,
            start_tick: 0,
        },
    ];
    let a = first_axis(&c);
    let mut s = LoopState::new(&c)?;
    let check_from = ticks - ticks / 10;
    let (mut lo, mut hi, mut last) = (f64::INFINITY, f64::NEG_INFINITY, f64::NAN);
    let (mut rlo, mut rhi, mut ratio) = (f64::INFINITY, f64::NEG_INFINITY, f64::NAN);
    let mut c_prev = 0.0;
    let per_tick = cfg.period_s * slope_n_per_s;
    for n in 0..ticks {
        let row = s.step().user1;
        let e = row.r[a] - row.c[a];
        if n >= check_from {
            lo = lo.min(e);
            hi = hi.max(e);
            last = e;
            ratio = (row.c[a] - c_prev) / per_tick;
            rlo = rlo.min(ratio);
            rhi = rhi.max(ratio);
        }
        c_prev = row.c[a];
    }
    let ok = last.is_finite() && hi - lo <= 1e-6 * (1.0 + last.abs());
    let ratio_ok = ratio.is_finite() && rhi - rlo <= 1e-6;
    Ok(RampTail {
        error_n: ok.then_some(last),
        dc_slope_ratio: ratio_ok.then_some(ratio),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::netloop::charpoly::discrete_plant;
    use crate::plant::{Axis, PlantSpec};
    use crate::predict::predict;

    fn thesis(k: f64, ke: f64, be: f64) -> LoopConfig {
        LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), 0.01, 1, ke, be, k, 0.0, 1.0)
    }

    #[test]
    fn c1_starts_at_zero_and_rises_one_tick_later() {
        let r = c1_step_response(&thesis(10.0, 1.0, 17.0), 10).unwrap();
        assert_eq!(r.values()[0], 0.0);
        assert!(r.values()[1] > 0.0);
        assert_eq!(r.initial(), 0.0);
        assert!((r.times_s()[5] - 0.05).abs() < 1e-15);
    }

    #[test]
    fn delayed_step_is_shifted() {
        let mut c = thesis(10.0, 1.0, 17.0);
        for (p, a) in c.profiles.iter_mut().zip([1.0, -1.0]) {
            *p = ForceProfile::Step {
                amplitude_n: a,
                start_tick: 100,
            };
        }
        let late = c1_step_response(&c, 110).unwrap();
        let now = c1_step_response(&thesis(10.0, 1.0, 17.0), 10).unwrap();
        assert_eq!(late.values(), now.values());
        assert_eq!(c1_step_response(&c, 100), Err(LoopResponseError::NoTicks));
    }

    #[test]
    fn horizon_follows_the_slowest_pole() {
        let c = thesis(10.0, 1.0, 17.0);
        let p = predict(&c, Axis::X).unwrap();
        let h = horizon_ticks(&p, 0.01);
        let tau = 0.01 / p.max_root_modulus.ln().abs();
        assert!((h as f64 * 0.01 - 15.0 * tau).abs() < 0.011, "{h}");
        // Unstable: the minimum.
        let u = predict(&thesis(1.0, 323.0, 0.0), Axis::X).unwrap();
        assert_eq!(horizon_ticks(&u, 0.01), MIN_HORIZON_TICKS);
    }

    /// Independent check of the ramp error: in steady state under opposite unit ramps
    /// the devices rest deflected (their velocity TF has a zero at s = 0), the
    /// couplings hold `Y_1 = −Y_2 = Ke·2p` with `p = g·Ks·E` the static deflection
    /// (`g = T·n(1)/d(1)` m/N, the ZOH plant's integrated static gain), and the VE
    /// ramps `C_1` at `k·(Y_1 − Y_2)` N/s = 1 N/s. Hence `E = 1/(4 k Ke Ks g)`.
    #[test]
    fn ramp_error_matches_force_balance() {
        let g = {
            let p = discrete_plant(&PlantSpec::Thesis(Axis::X), Axis::X, 0.01).unwrap();
            0.01 * p.num.eval(1.0) / p.den.eval(1.0)
        };
        for &(k, ke, be) in &[(1.0, 1.0, 17.0), (10.0, 1.0, 17.0), (0.01, 176.0, 19.9)] {
            let c = thesis(k, ke, be);
            let p = predict(&c, Axis::X).unwrap();
            let e = ramp_error_n(&c, 1.0, horizon_ticks(&p, 0.01))
                .unwrap()
                .unwrap();
            let expect = 1.0 / (4.0 * k * ke * g);
            assert!((e - expect).abs() < 1e-6 * expect, "k={k}: {e} vs {expect}");
        }
        // Ke = 0: marginal, the error grows without bound.
        let c = thesis(30.0, 0.0, 15.3);
        assert_eq!(ramp_error_n(&c, 1.0, 20_000).unwrap(), None);
    }
}
