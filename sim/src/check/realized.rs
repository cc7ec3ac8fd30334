//! The **realized rate**: how fast the loop that actually ran forgets a disturbance.
//!
//! The prediction is the pole radius ρ of the nominal loop (delay d every tick, the VE
//! force of the same tick). A recorded run follows its own schedule (which remote tick's
//! velocity and which server tick's force each row used). The realized rate is the
//! growth rate of the *input-free* loop along that schedule:
//!
//! 1. The recorded schedule is replayed with the same tick code
//!    ([`replay`](crate::netloop::replay::replay)) from rest, with an antisymmetric
//!    one-tick impulse `R_1 = +1 N, R_2 = −1 N` at tick 0 (the thesis's reduction assumes
//!    R₁ = −R₂) and no clamp, watchdog or human input after it. The loop is linear, so
//!    the server's force `C_1[n]` is the loop's impulse response along the schedule.
//! 2. After the pure-delay start (the schedule's largest lag plus two ticks) that
//!    response is a sum of modes `Σ a_k λ_k^n` on a time-invariant schedule. Its modes
//!    are identified by the matrix pencil method (Hua & Sarkar 1990): a Hankel matrix of
//!    the response, truncated to its numerical rank (singular values above
//!    [`RANK_REL_TOL`] of the largest), and the shift invariance of its right singular
//!    vectors. The number of modes is found, not assumed.
//! 3. **Realized ρ** is the largest `|λ_k|` of the modes that carry a visible share of
//!    the response (amplitude ≥ [`MODE_REL_AMPLITUDE`] of the largest sample), leaving
//!    out a mode at z = 1 (within [`BIAS_TOL`]).
//! 4. **Bias.** On a symmetric schedule the structural z = 1 modes (the sum of the
//!    coupling integrators, the devices' relative position) cancel in `C` and never
//!    appear. On an asymmetric schedule (jitter, unequal delays) they are no longer
//!    cancelled: the impulse leaves `C` offset by a constant. That mode is reported
//!    separately, as the constant offset of `C_1` per newton of impulse: the loop is
//!    marginal in that direction, not unstable.
//!
//! **Why not a plain renormalised power iteration.** A single propagated perturbation
//! converges to the top mode only as `(|λ_2|/|λ_1|)^n`: at k = 30, Ke = 1, be = 14.8,
//! d = 1 (ρ = 0.999330, next mode 0.990017) a slope fit of the renormalised response
//! read 0.998756 (no mode of the loop: a blend of the two) for ~20 000 ticks, longer
//! than a run. The pencil separates the modes from a few hundred ticks and, on the nominal
//! schedule, returns the predicted ρ to within 6.3e-12 at the five points of the tests
//! below (measured by printing the error in `nominal_schedule_realizes_the_predicted_rho`;
//! the test asserts 1e-6).
//!
//! On a time-varying schedule (real-time holds, jitter) the response is not a modal sum
//! and the pencil does not apply. The rate is then a Lyapunov estimate (`lyapunov`
//! below): impulses at [`IMPULSE_PLACES`] places along the schedule, each fitted by the
//! log-linear slope of the block peaks of its per-tick change, and the worst rate
//! kept. It is marked `time_invariant: false`, and `check` prints it without judging
//! by it (its bias and failure modes are in docs/experiments.md).

use crate::lti::eig::eigenvalues;
use crate::netloop::config::{ForceProfile, LoopConfig};
use crate::netloop::replay::{replay, ReplayError, Schedule};
use nalgebra::{Complex, DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Singular values below this fraction of the largest are numerical noise.
pub const RANK_REL_TOL: f64 = 1e-10;
/// A mode is visible when its amplitude over the window reaches this fraction of the
/// response's largest sample.
pub const MODE_REL_AMPLITUDE: f64 = 1e-6;
/// A mode within this distance of z = 1 is the structural (bias) mode.
pub const BIAS_TOL: f64 = 1e-6;
/// The response is used until it has fallen below this fraction of its peak for good
/// (below it, rounding dominates).
pub const FLOOR_REL: f64 = 1e-12;
/// Most modes identified (the pencil's model order cap).
pub const MAX_MODES: usize = 80;
/// Longest window fitted, ticks.
pub const MAX_WINDOW_TICKS: usize = 4000;
/// A modal fit this good (relative RMS residual) is taken; a worse one is retried on
/// half the window.
pub const PENCIL_GOOD_RESIDUAL: f64 = 1e-8;
/// Shortest window the pencil is retried on, ticks.
pub const MIN_PENCIL_WINDOW_TICKS: usize = 250;

/// The realized rate of one axis (see module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealizedRate {
    /// Largest modulus of the visible modes other than the z = 1 bias mode, per tick.
    pub rho_per_tick: f64,
    /// Envelope time constant `T/|ln ρ|`, s (decay if ρ < 1, growth if ρ > 1).
    pub time_constant_s: f64,
    /// The dominant mode's frequency `|arg λ|/T`, rad/s.
    pub freq_rad_s: f64,
    /// Number of modes the pencil identified (the numerical rank).
    pub modes: usize,
    /// Constant offset of `C_1` per newton of antisymmetric impulse, N/N, when a mode at
    /// z = 1 is visible (asymmetric schedules); None when `C` shows no such mode.
    pub bias_n_per_n: Option<f64>,
    /// Pencil path: relative RMS residual of the modal fit over the window. Lyapunov
    /// path: RMS residual of the log block peaks about the fitted slope.
    pub fit_residual: f64,
    /// Model-free cross-check, per tick. Pencil path: peak |response| of the last
    /// quarter against the quarter before it (None when the window is too short).
    /// Lyapunov path: the estimate itself.
    pub envelope_rho_per_tick: Option<f64>,
    /// First tick of the fitted window.
    pub window_start_tick: u64,
    /// Ticks fitted.
    pub window_ticks: u64,
    /// True on a time-invariant schedule (the pencil path: exact). On a time-varying
    /// one the rate is an estimate that `check` reports but does not judge by.
    pub time_invariant: bool,
    /// The definition, in one line (for check.json).
    pub method: String,
}

/// Why the realized rate could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RealizedError {
    /// The schedule cannot be replayed.
    #[error(transparent)]
    Replay(#[from] ReplayError),
    /// Too few ticks of response to identify modes.
    #[error("realized rate: {0} ticks of response after the start, at least 24 needed")]
    TooShort(usize),
    /// The axis is not 0, 1 or 2.
    #[error("realized rate: axis index {0} is not 0..=2")]
    BadAxis(usize),
    /// The response stayed zero (the schedule never closes the loop).
    #[error("realized rate: the impulse response is zero on this schedule")]
    NoResponse,
    /// The modal fit found no visible mode other than z = 1 (a rate of 0 would be a
    /// claim, not a measurement).
    #[error("realized rate: no visible mode besides z = 1 (fit residual {0:.1e})")]
    NoVisibleMode(f64),
}

/// Largest age, ticks, of any sample the schedule uses.
fn largest_lag(sched: &Schedule) -> u64 {
    let mut lag = 0;
    for u in &sched.users {
        for (n, e) in u.iter().enumerate() {
            for t in [e.xj_tick, e.c_tick].into_iter().flatten() {
                lag = lag.max((n as u64).saturating_sub(t));
            }
        }
    }
    for (n, e) in sched.server.iter().enumerate() {
        for t in [e.y1_tick, e.y2_tick].into_iter().flatten() {
            lag = lag.max((n as u64).saturating_sub(t));
        }
    }
    lag
}

/// The loop's impulse response `C_1[n]` on `axis` along `sched` (module docs, step 1).
pub fn impulse_response(
    cfg: &LoopConfig,
    sched: &Schedule,
    axis: usize,
) -> Result<Vec<f64>, RealizedError> {
    impulse_response_at(cfg, sched, axis, 0)
}

/// [`impulse_response`] with the impulse at tick `at` instead of 0.
pub fn impulse_response_at(
    cfg: &LoopConfig,
    sched: &Schedule,
    axis: usize,
    at: usize,
) -> Result<Vec<f64>, RealizedError> {
    if axis > 2 {
        return Err(RealizedError::BadAxis(axis));
    }
    let mut c = cfg.clone();
    let pulse = |a: f64| {
        let mut v = vec![0.0; at + 2];
        v[at] = a;
        ForceProfile::Samples(v)
    };
    c.profiles = [pulse(1.0), pulse(-1.0)];
    c.force_limit_n = None;
    c.axes = [false; 3];
    c.axes[axis] = true;
    let tr = replay(&c, sched)?;
    Ok(tr.server.iter().map(|r| r.c1[axis]).collect())
}

/// True when every tick from `from` on uses samples of the same ages (a time-invariant
/// schedule, on which the response is exactly a modal sum).
fn lags_constant(sched: &Schedule, from: usize) -> bool {
    let lag = |n: usize, t: Option<u64>| t.map(|t| n as i64 - t as i64);
    let user = |i: usize, n: usize| {
        let e = sched.users[i][n];
        (lag(n, e.xj_tick), lag(n, e.c_tick))
    };
    let server = |n: usize| {
        let e = sched.server[n];
        (lag(n, e.y1_tick), lag(n, e.y2_tick))
    };
    let len = sched.server.len();
    (from..len).all(|n| {
        n == from
            || (user(0, n) == user(0, from)
                && user(1, n) == user(1, from)
                && server(n) == server(from))
    })
}

/// The realized rate of `cfg` on `axis` along `sched` (module docs).
///
/// On a time-invariant schedule (every tick after the start uses samples of the same
/// ages) the modes come from the matrix pencil, exactly. On a time-varying one the
/// response is not a modal sum; the rate is then the top Lyapunov exponent estimated
/// from the response itself: the log-linear slope of the per-block peaks of the
/// per-tick change `C_1[n] − C_1[n−1]` (the change removes the constant z = 1 offset)
/// over the second half of the response above the rounding floor, and the bias is the
/// offset `C_1` settles at.
pub fn realized_rate(
    cfg: &LoopConfig,
    sched: &Schedule,
    axis: usize,
) -> Result<RealizedRate, RealizedError> {
    let h = impulse_response(cfg, sched, axis)?;
    let skip = (largest_lag(sched) as usize + 2).min(h.len());
    let tail = &h[skip..];
    let peak = tail.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if peak <= 0.0 || !peak.is_finite() {
        return Err(RealizedError::NoResponse);
    }
    let t = cfg.period_s;
    if !lags_constant(sched, skip) {
        return lyapunov(cfg, sched, axis, skip);
    }
    // Use the response until it has fallen below the floor for good.
    let last = tail
        .iter()
        .rposition(|v| v.abs() > FLOOR_REL * peak)
        .map_or(0, |i| i + 1);
    let w_max = last.min(MAX_WINDOW_TICKS);
    if w_max < 24 {
        return Err(RealizedError::TooShort(w_max));
    }
    // The modal model is exact on a time-invariant schedule, so its residual says
    // whether the pencil found the modes. On a long window a slow mode's energy can
    // bury the fast ones below the rank tolerance (a 4000-tick window at k = 30,
    // be = 14.0 gave a 3e-4 residual and a rate 1.8e-5 off); the window is then
    // halved, down to [`MIN_PENCIL_WINDOW_TICKS`], and the best-fitting one kept.
    // Each window is normalised by its own peak (a growing response normalised by a
    // later, larger peak left its early window below the visibility threshold).
    let mut best: Option<PencilFit> = None;
    let mut w = w_max;
    loop {
        let pk = tail[..w].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if pk > 0.0 {
            let y: Vec<f64> = tail[..w].iter().map(|v| v / pk).collect();
            let (lambdas, modes) = pencil(&y);
            let (amps, residual) = amplitudes(&y, &lambdas);
            if best.as_ref().is_none_or(|b| residual < b.residual) {
                best = Some(PencilFit {
                    window: w,
                    peak: pk,
                    lambdas,
                    modes,
                    amps,
                    residual,
                });
            }
        }
        if best
            .as_ref()
            .is_some_and(|b| b.residual <= PENCIL_GOOD_RESIDUAL)
            || w / 2 < MIN_PENCIL_WINDOW_TICKS
        {
            break;
        }
        w /= 2;
    }
    let Some(PencilFit {
        window: w,
        peak,
        lambdas,
        modes,
        amps,
        residual: fit_residual,
    }) = best
    else {
        return Err(RealizedError::NoResponse);
    };
    let y: Vec<f64> = tail[..w].iter().map(|v| v / peak).collect();
    let mut rho = 0.0f64;
    let mut dom = Complex::new(0.0, 0.0);
    let mut bias = None;
    for (l, (a, reach)) in lambdas.iter().zip(&amps) {
        let m = l.norm();
        if (l - Complex::new(1.0, 0.0)).norm() < BIAS_TOL {
            if *reach >= MODE_REL_AMPLITUDE {
                // Amplitude of a z = 1 mode, back in N per N of impulse.
                bias = Some(bias.unwrap_or(0.0) + a.re * peak);
            }
            continue;
        }
        if *reach >= MODE_REL_AMPLITUDE && m > rho {
            rho = m;
            dom = *l;
        }
    }
    if rho == 0.0 {
        return Err(RealizedError::NoVisibleMode(fit_residual));
    }
    Ok(RealizedRate {
        rho_per_tick: rho,
        time_constant_s: time_constant(rho, t),
        freq_rad_s: dom.im.atan2(dom.re).abs() / t,
        modes,
        bias_n_per_n: bias,
        fit_residual,
        envelope_rho_per_tick: envelope_rate(&y),
        window_start_tick: skip as u64,
        window_ticks: w as u64,
        time_invariant: true,
        method: "time-invariant schedule: matrix pencil on the input-free loop's response \
                 to an antisymmetric 1 N impulse; largest visible mode, z = 1 bias mode apart"
            .into(),
    })
}

fn time_constant(rho: f64, t: f64) -> f64 {
    if rho > 0.0 && rho != 1.0 {
        t / rho.ln().abs()
    } else {
        f64::INFINITY
    }
}

/// Where the time-varying decay estimate stops: the per-tick change has fallen below
/// this fraction of its peak for 16 ticks (further down, the schedule's holds re-excite
/// the decaying modes from the z = 1 offset, measured at 1e-10..1e-7 of the peak, which
/// is forcing, not growth).
pub const DECAY_FLOOR_REL: f64 = 1e-6;

/// Smallest peak response, N per N of impulse, that a time-varying estimate is made from.
pub const MIN_RESPONSE_N_PER_N: f64 = 1e-9;

/// Impulses injected at this many places along a time-varying schedule; the worst
/// (largest) rate is reported.
pub const IMPULSE_PLACES: usize = 4;

/// The time-varying case of [`realized_rate`]: the worst rate over impulses at
/// [`IMPULSE_PLACES`] places along the schedule.
fn lyapunov(
    cfg: &LoopConfig,
    sched: &Schedule,
    axis: usize,
    skip: usize,
) -> Result<RealizedRate, RealizedError> {
    let n = sched.server.len();
    let mut best: Option<RealizedRate> = None;
    let mut last_err = RealizedError::NoResponse;
    for k in 0..IMPULSE_PLACES {
        let at = skip + k * n.saturating_sub(skip) / IMPULSE_PLACES;
        let h = impulse_response_at(cfg, sched, axis, at)?;
        // The fit starts at the peak change, so no pure-delay start needs skipping here.
        let from = at.min(h.len());
        match lyapunov_one(&h[from..], cfg.period_s, from) {
            Ok(r) => {
                if best
                    .as_ref()
                    .is_none_or(|b| r.rho_per_tick > b.rho_per_tick)
                {
                    best = Some(r);
                }
            }
            Err(e) => last_err = e,
        }
    }
    best.ok_or(last_err)
}

/// The rate of one impulse response `tail` (from tick `start` on).
fn lyapunov_one(tail: &[f64], t: f64, start: usize) -> Result<RealizedRate, RealizedError> {
    let peak = tail.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // An impulse the schedule swallowed (placed on a tick a stalled client skipped)
    // leaves only rounding: not a response to measure.
    if peak <= MIN_RESPONSE_N_PER_N || !peak.is_finite() {
        return Err(RealizedError::NoResponse);
    }
    let dh: Vec<f64> = tail.windows(2).map(|w| (w[1] - w[0]) / peak).collect();
    let (imax, dpeak) =
        dh.iter().enumerate().fold(
            (0, 0.0f64),
            |(i, m), (j, v)| if v.abs() > m { (j, v.abs()) } else { (i, m) },
        );
    // The fit runs from the peak change until the change stays below the floor for
    // 16 ticks (or to the end: a growing response never gets there).
    let mut end = dh.len();
    let mut quiet = 0;
    for (j, v) in dh.iter().enumerate().skip(imax) {
        if v.abs() < DECAY_FLOOR_REL * dpeak {
            quiet += 1;
            if quiet == 16 {
                end = j + 1 - 16;
                break;
            }
        } else {
            quiet = 0;
        }
    }
    let span = end - imax;
    if span < 8 {
        return Err(RealizedError::TooShort(span));
    }
    let block = (span / 16).max(2);
    let peaks: Vec<f64> = dh[imax..end]
        .chunks(block)
        .filter(|c| c.len() == block)
        .map(|c| {
            c.iter()
                .fold(0.0f64, |m, v| m.max(v.abs()))
                .max(f64::MIN_POSITIVE)
        })
        .collect();
    // Log-linear least squares over the second half of the blocks.
    let half = &peaks[peaks.len() / 2..];
    let k = half.len() as f64;
    let (sx, sy) = half
        .iter()
        .enumerate()
        .fold((0.0, 0.0), |(a, b), (i, p)| (a + i as f64, b + p.ln()));
    let (mx, my) = (sx / k, sy / k);
    let (mut sxy, mut sxx, mut ss) = (0.0, 0.0, 0.0);
    for (i, p) in half.iter().enumerate() {
        let dx = i as f64 - mx;
        sxy += dx * (p.ln() - my);
        sxx += dx * dx;
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    for (i, p) in half.iter().enumerate() {
        let e = p.ln() - my - slope * (i as f64 - mx);
        ss += e * e;
    }
    let rho = (slope / block as f64).exp();
    // The offset C settles at, when the change decays (the z = 1 mode made visible).
    let end_c = &tail[tail.len() - (tail.len() / 8).max(1)..];
    let settled = end_c.iter().sum::<f64>() / end_c.len() as f64;
    let bias = (rho < 1.0 && settled.abs() > 1e-9 * peak).then_some(settled);
    Ok(RealizedRate {
        rho_per_tick: rho,
        time_constant_s: time_constant(rho, t),
        freq_rad_s: 0.0,
        modes: 0,
        bias_n_per_n: bias,
        fit_residual: (ss / k).sqrt(),
        envelope_rho_per_tick: Some(rho),
        window_start_tick: (start + imax) as u64,
        window_ticks: span as u64,
        time_invariant: false,
        method: format!(
            "time-varying schedule: Lyapunov rate from the log-linear slope of the block peaks \
             of the per-tick change of C_1 after an antisymmetric 1 N impulse, from its peak \
             until it stays below {DECAY_FLOOR_REL:e} of it; the worst of {IMPULSE_PLACES} \
             impulses along the schedule (fit_residual: RMS of log residuals); bias: the \
             offset C_1 settles at"
        ),
    })
}

/// One window's modal fit.
struct PencilFit {
    /// Ticks fitted.
    window: usize,
    /// The window's peak |response| (the normalisation).
    peak: f64,
    /// The modes.
    lambdas: Vec<Complex<f64>>,
    /// Their number (the numerical rank).
    modes: usize,
    /// Per mode: (amplitude at the window start, reach).
    amps: Vec<(Complex<f64>, f64)>,
    /// Relative RMS residual.
    residual: f64,
}

/// The modes of `y` by the matrix pencil (module docs, step 2) and their count.
fn pencil(y: &[f64]) -> (Vec<Complex<f64>>, usize) {
    let n = y.len();
    let max_modes = MAX_MODES.min(n / 4);
    let p = (2 * max_modes).min(n / 2);
    let rows = n - p;
    let hankel = DMatrix::from_fn(rows, p + 1, |r, c| y[r + c]);
    let svd = hankel.svd(false, true);
    let s = &svd.singular_values;
    let s0 = s.iter().fold(0.0f64, |m, v| m.max(*v));
    let rank = s
        .iter()
        .filter(|v| **v > RANK_REL_TOL * s0)
        .count()
        .clamp(1, max_modes);
    let Some(vt) = svd.v_t else {
        return (Vec::new(), 0);
    };
    // nalgebra sorts singular values in descending order, so the first `rank` rows of
    // Vᵀ span the signal subspace. V' (p+1 × rank); V1 = V' without its last row,
    // V2 without its first; V2 ≈ V1·Ψ with eig(Ψ) = the modes.
    let v = vt.rows(0, rank).transpose();
    let v1 = v.rows(0, p).into_owned();
    let v2 = v.rows(1, p).into_owned();
    let psi = match v1.pseudo_inverse(1e-14) {
        Ok(pi) => pi * v2,
        Err(_) => return (Vec::new(), 0),
    };
    (eigenvalues(&psi), rank)
}

/// Least-squares amplitudes of the modes over the window as (amplitude at the window
/// start, largest magnitude over the window), and the relative RMS residual.
#[allow(clippy::type_complexity)]
fn amplitudes(y: &[f64], lambdas: &[Complex<f64>]) -> (Vec<(Complex<f64>, f64)>, f64) {
    if lambdas.is_empty() {
        return (Vec::new(), 1.0);
    }
    let n = y.len();
    let mut vander = DMatrix::<Complex<f64>>::zeros(n, lambdas.len());
    for (k, l) in lambdas.iter().enumerate() {
        // Scale growing modes so their last sample is 1 (keeps the matrix balanced).
        let m = l.norm();
        let scale = if m > 1.0 {
            m.powi(-(n as i32 - 1))
        } else {
            1.0
        };
        let mut z = Complex::new(scale, 0.0);
        for r in 0..n {
            vander[(r, k)] = z;
            z *= l;
        }
    }
    let rhs = DVector::from_iterator(n, y.iter().map(|v| Complex::new(*v, 0.0)));
    let svd = vander.clone().svd(true, true);
    let Ok(a) = svd.solve(&rhs, 1e-13) else {
        return (vec![(Complex::new(0.0, 0.0), 0.0); lambdas.len()], 1.0);
    };
    let resid = (&vander * &a - &rhs).norm() / rhs.norm().max(f64::MIN_POSITIVE);
    // A column's largest entry is 1 (its first for a decaying mode, its last for a
    // growing one), so |a| is the mode's reach; undo the scaling for the start value.
    let amps = a
        .iter()
        .zip(lambdas)
        .map(|(a, l)| {
            let m = l.norm();
            let start = if m > 1.0 {
                a * m.powi(-(n as i32 - 1))
            } else {
                *a
            };
            (start, a.norm())
        })
        .collect();
    (amps, resid)
}

/// Envelope growth per tick: peak |y| of the last quarter against the quarter before it.
fn envelope_rate(y: &[f64]) -> Option<f64> {
    let q = y.len() / 4;
    if q < 8 {
        return None;
    }
    let peak = |s: &[f64]| s.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let a = peak(&y[y.len() - 2 * q..y.len() - q]);
    let b = peak(&y[y.len() - q..]);
    if a > 0.0 && b > 0.0 {
        Some((b / a).powf(1.0 / q as f64))
    } else {
        None
    }
}

#[cfg(test)]
#[path = "realized_tests.rs"]
mod tests;
