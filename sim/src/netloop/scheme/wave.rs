//! The wave-variable channel on the cross path (Anderson & Spong 1989; Niemeyer &
//! Slotine 1991, 2004), per axis, impedance b (N·s/m):
//! `u = (b·ẋ + F)/√(2b)`, `v = (b·ẋ − F)/√(2b)`, power into a port `F·ẋ = (u² − v²)/2`.
//!
//! Channel j→i (it carries user j's motion to user i's coupling):
//! - sender end, user j: `ẋ = X_j[n]` (the device velocity), the returned wave
//!   `v_j[n] = v_i[n − d_back]` arrives, and `u_j[n] = √(2b)·X_j[n] − v_j[n]` leaves;
//!   the channel's force at this end is `F_j = b·X_j − √(2b)·v_j` (recorded, see
//!   `docs/schemes.md` for where it goes);
//! - receiver end, user i: `u_i[n] = u_j[n − d_fwd]` arrives; the coupling (4-39)
//!   pulls the channel's far end towards device i with `Y_i`, so the channel delivers
//!   `F_s = −Y_i` at velocity `ẋ_s`: `ẋ_s = (√(2b)·u_i + Y_i)/b`,
//!   `v_i[n] = u_i[n] + √(2/b)·Y_i[n]` returns.
//!
//! The receiver's algebraic loop (`Y_i` needs `ẋ_s`, `ẋ_s` needs `Y_i`) is solved
//! exactly, since the coupling is affine in its input: with `A = Y_i[n−1] − be·O_i[n−1]`
//! and `g = be + T·Ke`, `Y_i = (A + g·X_i − g·√(2/b)·u_i)/(1 + g/b)`; `1 + g/b > 0`
//! for every admissible coupling.

use super::super::client_step::{coupling_step, CouplingState};
use super::super::config::Coupling;
use super::super::delay::DelayLine;

/// What the receiving end of a wave channel computed at one tick (per axis).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WaveReceive {
    /// `O_i[n] = X_i[n] − ẋ_s[n]`, m/s.
    pub o: [f64; 3],
    /// `Y_i[n]`, N.
    pub y: [f64; 3],
    /// The velocity of the channel's far end, `ẋ_s[n]`, m/s (the raw loop's `X_j[n−d]`).
    pub xs: [f64; 3],
    /// The returned wave `v_i[n]`, √W.
    pub v: [f64; 3],
}

/// The sender end at one tick: returns `(u_j[n], F_j[n])` per axis from the device
/// velocity `x_j` (m/s) and the arrived return wave `v_j` (√W).
#[inline(always)]
pub fn wave_send(b: f64, x_j: [f64; 3], v_j: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let s = (2.0 * b).sqrt();
    let mut u = [0.0; 3];
    let mut f = [0.0; 3];
    for a in 0..3 {
        u[a] = s * x_j[a] - v_j[a];
        f[a] = b * x_j[a] - s * v_j[a];
    }
    (u, f)
}

/// The receiver end at one tick with the coupling's state: solves the algebraic loop
/// (module docs), runs the coupling step (4-39) on `O_i = X_i − ẋ_s` and returns the
/// returned wave from the coupling's actual output.
#[inline(always)]
pub fn wave_receive(
    state: &mut CouplingState,
    coupling: &Coupling,
    period_s: f64,
    b: f64,
    x_i: [f64; 3],
    u_i: [f64; 3],
) -> WaveReceive {
    let g = coupling.be + period_s * coupling.ke;
    let r = (2.0 / b).sqrt();
    let s = (2.0 * b).sqrt();
    let mut xs = [0.0; 3];
    for a in 0..3 {
        let base = state.y_prev[a] - coupling.be * state.o_prev[a];
        let y = (base + g * x_i[a] - g * r * u_i[a]) / (1.0 + g / b);
        xs[a] = (s * u_i[a] + y) / b;
    }
    let (o, y) = coupling_step(state, coupling, period_s, x_i, xs);
    WaveReceive {
        o,
        y,
        xs,
        v: wave_return(b, u_i, y),
    }
}

/// The return wave `v_i = u_i + √(2/b)·Y_i` of a receiving end whose coupling force is
/// `y` (N): [`wave_receive`]'s, and that of a tick on which the coupling is held.
#[inline(always)]
pub fn wave_return(b: f64, u_i: [f64; 3], y: [f64; 3]) -> [f64; 3] {
    let r = (2.0 / b).sqrt();
    [u_i[0] + r * y[0], u_i[1] + r * y[1], u_i[2] + r * y[2]]
}

/// The rule by which a wave end takes the partner's waves (both arrive in one
/// sample: the forward wave `u` of one channel and the return wave `v` of the other):
/// **each sample's waves are applied at most once**, in the order of their ticks. A
/// tick whose sample is not newer than the last one applied (a playout miss holding
/// an older sample, a loss, a held relay) applies zero waves instead.
///
/// Why: a line's energy is `(T/2)·u²` per sample; applying each sample at most once
/// means a line can deliver at most what entered it, for any delay variation and any
/// loss pattern, so the channel stays passive (energy out ≤ energy in). Holding a
/// wave delivers its energy again on every held tick, which generates energy (the
/// same mechanism by which a growing time-varying delay does in continuous time,
/// Chopra, Spong, Hirche & Buss 2003, who restore passivity with the gain
/// `√(1 − Ṫ)`); zero on loss is the passive packet-loss rule of Hirche & Buss 2004,
/// who show that a hold of the last sample is not passive. A zero
/// wave at the receiver makes its end look like a matched termination for that
/// tick (`ẋ_s = Y/b`), at the sender a pure damper (`F_j = b·X_j`). The share of the
/// partner's motion a missed sample carried is restored later, within its energy,
/// by [`super::wave_drift::WaveEnd`], which runs this rule first.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WaveIntake {
    /// Tick of the last sample whose waves were applied.
    last: Option<u64>,
}

/// The waves one end applies at a tick: `(u, v, zeroed)`.
pub type WaveTake = ([f64; 3], [f64; 3], bool);

impl WaveIntake {
    /// The waves to apply at this tick from the sample of remote tick `src` (None: no
    /// sample yet) carrying `u` and `v` (√W), and whether they were zeroed because the
    /// sample had been applied already (or an older one came).
    #[inline(always)]
    pub fn take(&mut self, src: Option<u64>, u: [f64; 3], v: [f64; 3]) -> WaveTake {
        match self.admit(src) {
            Some(_) => (u, v, false),
            None => ([0.0; 3], [0.0; 3], self.started()),
        }
    }

    /// The rule alone: whether the sample of remote tick `src` is applied at this
    /// tick, and if so how many samples before it were never applied (the tick gap
    /// since the last one applied, or since tick 0 for the first): Some(missed).
    /// None: zero waves (no sample yet, a repeat or an older sample).
    #[inline(always)]
    pub fn admit(&mut self, src: Option<u64>) -> Option<u64> {
        match src {
            Some(t) if self.last.is_none_or(|l| t > l) => {
                let missed = t - self.last.map_or(0, |l| l + 1);
                self.last = Some(t);
                Some(missed)
            }
            _ => None,
        }
    }

    /// Whether a sample has been applied yet (a zero wave after that is flagged).
    #[inline(always)]
    pub fn started(&self) -> bool {
        self.last.is_some()
    }
}

/// The position drift of the wave channel that carries user j's motion to user i, on
/// axis `axis`, per tick: the channel's far end `T·Σ ẋ_s` (with `ẋ_s = X_i − O_i` from
/// user i's rows) minus user j's position `delay` ticks ago, `T·Σ_{k ≤ n − delay} X_j[k]`
/// (from user j's rows), m. The coupling's spring acts on this difference on top of the
/// partner's motion; at a constant delay it is a transient that returns to zero as
/// the forces settle; every wave sample zeroed ([`WaveIntake`]) or lost leaves a
/// permanent part unless the drift correction ([`super::wave_drift`]) restores it
/// (`docs/schemes.md`, "Position drift").
pub fn position_drift_m(
    period_s: f64,
    rows_i: &[crate::netloop::record::UserRow],
    rows_j: &[crate::netloop::record::UserRow],
    delay: usize,
    axis: usize,
) -> Vec<f64> {
    let mut far = 0.0;
    let mut partner = 0.0;
    rows_i
        .iter()
        .enumerate()
        .map(|(n, r)| {
            far += period_s * (r.x[axis] - r.o[axis]);
            if let Some(rj) = n.checked_sub(delay).and_then(|k| rows_j.get(k)) {
                partner += period_s * rj.x[axis];
            }
            far - partner
        })
        .collect()
}

/// One wave channel's two delay lines: `fwd` carries `u` from the sender to the
/// receiver (`d_fwd` ticks), `back` carries `v` from the receiver to the sender
/// (`d_back` ticks). Both delays are at least 1 (checked by
/// [`super::Scheme::validate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct WaveChannel {
    /// `u` in flight, oldest first.
    pub fwd: DelayLine,
    /// `v` in flight, oldest first.
    pub back: DelayLine,
}

impl WaveChannel {
    /// A channel at rest (no wave in flight).
    pub fn new(d_fwd: usize, d_back: usize) -> WaveChannel {
        WaveChannel {
            fwd: DelayLine::new(d_fwd),
            back: DelayLine::new(d_back),
        }
    }

    /// The return wave arriving at the sender at this tick, `v_i[n − d_back]`.
    #[inline(always)]
    pub fn arrived_back(&self) -> [f64; 3] {
        self.back.oldest()
    }

    /// Sends `u_j[n]` and returns the forward wave arriving now, `u_j[n − d_fwd]`.
    #[inline(always)]
    pub fn push_fwd(&mut self, u: [f64; 3]) -> [f64; 3] {
        self.fwd.push(u)
    }

    /// Sends `v_i[n]` back.
    #[inline(always)]
    pub fn push_back(&mut self, v: [f64; 3]) {
        self.back.push(v);
    }

    /// The energy in flight on axis `axis`, J: `(T/2)·Σ (u² + v²)` over both lines.
    pub fn stored_energy_j(&self, period_s: f64, axis: usize) -> f64 {
        let e: f64 = self
            .fwd
            .contents()
            .iter()
            .chain(self.back.contents().iter())
            .map(|w| w[axis] * w[axis])
            .sum();
        0.5 * period_s * e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two ends' port powers `F·ẋ` equal `(u² − v²)/2` (the √(2b) scaling: with
    /// 2b in its place this identity fails).
    #[test]
    fn port_power_is_half_the_wave_power_difference() {
        let b = 33.0;
        let (u, f) = wave_send(b, [0.2, 0.0, 0.0], [0.7, 0.0, 0.0]);
        let p = f[0] * 0.2;
        assert!((p - 0.5 * (u[0] * u[0] - 0.49)).abs() < 1e-12, "{p}");
        let c = Coupling {
            ke: 1300.0,
            be: 33.0,
        };
        let mut s = CouplingState::default();
        let r = wave_receive(&mut s, &c, 0.001, b, [0.1, 0.0, 0.0], [0.5, 0.0, 0.0]);
        // Power out of the channel at the receiver: F_s·ẋ_s with F_s = −Y.
        let p_out = -r.y[0] * r.xs[0];
        assert!((p_out - 0.5 * (0.25 - r.v[0] * r.v[0])).abs() < 1e-12);
        // The algebraic loop is solved: ẋ_s is consistent with the coupling's Y.
        let xs = ((2.0 * b).sqrt() * 0.5 + r.y[0]) / b;
        assert!((xs - r.xs[0]).abs() < 1e-12);
        // A wrong scaling (2b in place of √(2b)) breaks the identity.
        let wrong_u = (b * 0.2 + f[0]) / (2.0 * b);
        assert!((p - 0.5 * (wrong_u * wrong_u - 0.49)).abs() > 1e-3);
    }

    /// Each sample's waves once, in tick order: a repeat or an older sample gives zero
    /// waves and says so; a newer one is applied again after a miss.
    #[test]
    fn the_intake_applies_each_sample_at_most_once() {
        let (u, v) = ([1.0, 0.0, 0.0], [2.0, 0.0, 0.0]);
        let mut w = WaveIntake::default();
        assert_eq!(w.take(None, u, v), ([0.0; 3], [0.0; 3], false));
        assert_eq!(w.take(Some(3), u, v), (u, v, false));
        assert_eq!(w.take(Some(3), u, v), ([0.0; 3], [0.0; 3], true));
        assert_eq!(w.take(Some(2), u, v), ([0.0; 3], [0.0; 3], true));
        assert_eq!(w.take(None, u, v), ([0.0; 3], [0.0; 3], true));
        assert_eq!(w.take(Some(5), u, v), (u, v, false));
    }

    /// The channel stores what enters minus what leaves: over any run from rest the
    /// energy in flight equals the integral of the port powers, and is never negative.
    #[test]
    fn the_channel_is_lossless_and_passive() {
        let b = 10.0;
        let t = 0.001;
        let mut ch = WaveChannel::new(7, 5);
        let c = Coupling {
            ke: 500.0,
            be: 20.0,
        };
        let mut s = CouplingState::default();
        let mut e_in = 0.0;
        for n in 0..500 {
            let xj = (n as f64 * 0.05).sin();
            let xi = (n as f64 * 0.031).cos() * 0.3;
            let vj = ch.arrived_back();
            let (u, f) = wave_send(b, [xj, 0.0, 0.0], vj);
            let ui = ch.push_fwd(u);
            let r = wave_receive(&mut s, &c, t, b, [xi, 0.0, 0.0], ui);
            ch.push_back(r.v);
            e_in += t * (f[0] * xj - (-r.y[0]) * r.xs[0]);
            let stored = ch.stored_energy_j(t, 0);
            assert!(stored >= 0.0);
            assert!(
                (stored - e_in).abs() < 1e-9 * (1.0 + stored),
                "{n}: {stored} vs {e_in}"
            );
        }
        assert!(e_in > 1e-3, "the test drove the channel");
    }
}
