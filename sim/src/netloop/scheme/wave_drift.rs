//! Position-drift correction of the wave channel (Niemeyer & Slotine 2004's wave
//! integral, with an energy-bounded correction): each sample carries, besides its
//! waves `u` and `v` (√W), the sender's running integrals `U = T·Σ u` and `V = T·Σ v`
//! (√W·s, per axis), and the receiving end restores the part of the integral that
//! misses took away, spending no more energy than the missed samples carried.
//!
//! **Bookkeeping at the receiving end, per line (`u` and `v`) and axis.**
//! - `Û` (`applied`): `T·Σ` of the arrived waves actually applied, in tick order,
//!   with the same expression as the sender's (`Û += T·u`); a zeroed tick adds
//!   nothing. With no miss `Û` and `U` are the same sum bit for bit.
//! - At a sample that follows `m ≥ 1` missed samples (a tick gap the
//!   [`WaveIntake`] saw): `ΔU = U − Û` is the wave lost so far; its new part
//!   `ΔU − found` is added to `owed` (the integral still to restore) and the
//!   reservoir is credited `(ΔU − found)²/(2·T·m)`, J. Why this is safe: the `m`
//!   missed samples `w_1..w_m` carried `(T/2)·Σ w_k²` into the line and never came
//!   out; by Cauchy-Schwarz `(Σ w_k)² ≤ m·Σ w_k²`, so with `L = T·Σ w_k` they carried
//!   at least `L²/(2·T·m)`. Only the newly discovered part is credited (`found`
//!   keeps the rest), so no lost wave is credited twice; a sample with no gap
//!   before it credits nothing and adds nothing to `owed` (so with no miss the
//!   correction is not even computed: δ is exactly 0.0, and the integrals'
//!   rounding differences after a miss are never mistaken for a loss).
//! - A gap longer than [`WAVE_DRIFT_MAX_GAP`] samples is an outage: its lost wave is
//!   booked as found and dropped, neither owed nor credited.
//! - Each tick the end applies `w + δ` with `δ = owed/(τ·T)` ([`WAVE_DRIFT_TAU_TICKS`]),
//!   capped so that the extra energy it delivers, `(T/2)·((w + δ)² − w²) =
//!   (T/2)·(δ² + 2·w·δ)`, does not exceed the reservoir, which is debited by it (a δ
//!   against the wave delivers less and credits it). `owed` falls by `T·δ`.
//! - It waits (δ = 0) while the wave runs in the correction's direction by more than
//!   half of it (`sign(δ)·w > |δ|/2`): there the cross term `2·w·δ` costs more than
//!   `δ²`, and a lost wave is typically lost while the wave has its sign, so
//!   restoring it at once costs about twice what the bound credited and empties the
//!   reservoir with the drift half corrected. Waiting for the wave to pass or come
//!   to rest spends the reservoir where it restores the most integral per joule.
//!   Measured on the closed-loop corpus of `sim/tests/wave_losses.rs`: the drift
//!   left is 5 % of the uncorrected one without the wait (13 % in the worst case),
//!   1e-6 of it with the wait.
//!
//! **Passivity by construction.** Per line and axis the energy delivered is
//! `Σ_applied (T/2)·w² + Σ extra` and the energy that entered is
//! `Σ_sent (T/2)·w² ≥ Σ_applied (T/2)·w² + Σ credits`; the reservoir is
//! `Σ credits − Σ extra ≥ 0` at every tick, so delivered ≤ entered.
//!
//! Where the source is vague: Niemeyer & Slotine 2004 add the integral's
//! difference to the wave through a first-order filter (a bandwidth λ) and bound
//! it by the lost energy; they do not say how the receiver knows that energy. Here
//! it is the Cauchy-Schwarz lower bound from the tick gap, the only bound the
//! receiver can compute without the lost samples themselves.

use super::wave::WaveIntake;

/// The correction's time constant τ, ticks: `δ = owed/(τ·T)` restores a lost
/// integral geometrically, 1/e of it left after τ ticks (20 ms at 1 kHz). Why 20:
/// spreading the correction over τ ticks costs about `owed²/(4·T·τ)` on top of the
/// cross term with the wave, against a credit of `owed²/(2·T·m)`, so any τ ≥ m/2
/// can afford a gap of m samples on a quiet line; 20 covers gaps of up to 40
/// samples, keeps the correction's force at the hand a smooth ramp rather than a
/// one-tick step (the coupling's spring acts on the far end's position), and is
/// still short against the loop's slowest mode (about 1 s), so the drift is gone
/// well before it shows.
pub const WAVE_DRIFT_TAU_TICKS: f64 = 20.0;

/// The longest gap, samples, whose lost wave is restored: 2τ, the longest whose
/// restoration the credit affords on a quiet line (see [`WAVE_DRIFT_TAU_TICKS`]). A
/// longer gap is an outage, not a miss: over it the partner's watchdog faded and the
/// coupling held on purpose, and restoring the partner's whole motion during it would
/// pull the far end through it within τ, a jolt at the hand (measured: a 300 ms
/// client stall restored that way drove the device port's passivity observer below
/// −1 J and stopped the run). Its wave is booked as found and dropped, as without
/// the correction.
pub const WAVE_DRIFT_MAX_GAP: u64 = 2 * WAVE_DRIFT_TAU_TICKS as u64;

/// How the receiving end handles the wave lost to misses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WaveCorrection {
    /// No correction: the lost wave's share of the partner's motion stays lost (the
    /// position drift is measured, not corrected; recordings made before the
    /// correction existed replay with this).
    Off,
    /// The energy-bounded correction (module docs): passive by construction. The
    /// default.
    #[default]
    Capped,
    /// The same correction with no cap: it restores the integral whatever the
    /// energy. Not passive; kept to show that the cap matters.
    Uncapped,
}

/// What one sample carries for the wave scheme, per axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WaveSample {
    /// The forward wave `u` of the channel the sender sends on, √W.
    pub u: [f64; 3],
    /// The return wave `v` of the channel the sender receives on, √W.
    pub v: [f64; 3],
    /// The sender's `U = T·Σ u` through this sample's tick, √W·s.
    pub u_int: [f64; 3],
    /// The sender's `V = T·Σ v` through this sample's tick, √W·s.
    pub v_int: [f64; 3],
}

/// A sender's running wave integrals `U = T·Σ u`, `V = T·Σ v` (√W·s per axis), over
/// the samples it sent, in tick order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WaveIntegrals {
    /// `U`, √W·s.
    pub u: [f64; 3],
    /// `V`, √W·s.
    pub v: [f64; 3],
}

impl WaveIntegrals {
    /// Adds this tick's sent waves `u`, `v` (√W) over `period_s` (s) and returns the
    /// sample to send. The receiver accumulates with the same expression.
    #[inline(always)]
    pub fn send(&mut self, period_s: f64, u: [f64; 3], v: [f64; 3]) -> WaveSample {
        for a in 0..3 {
            self.u[a] += period_s * u[a];
            self.v[a] += period_s * v[a];
        }
        WaveSample {
            u,
            v,
            u_int: self.u,
            v_int: self.v,
        }
    }
}

/// One line's bookkeeping at the receiving end, per axis (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriftLine {
    /// `Û`: `T·Σ` of the arrived waves applied, √W·s.
    pub applied: [f64; 3],
    /// The part of `U − Û` already credited, √W·s.
    pub found: [f64; 3],
    /// The lost integral not yet restored, √W·s.
    pub owed: [f64; 3],
    /// Energy the correction may still deliver, J (≥ 0 with [`WaveCorrection::Capped`]).
    pub reservoir_j: [f64; 3],
}

/// The largest `|δ| ≤ |want|` in the direction of `want` whose extra energy
/// `(T/2)·((w + δ)² − w²)` is at most `reservoir_j` (J), for a wave `w` (√W).
#[inline]
fn cap(want: f64, w: f64, reservoir_j: f64, period_s: f64) -> f64 {
    // With a = s·δ ≥ 0 and ws = s·w: (T/2)·(a² + 2·ws·a) ≤ R ⇔ a ≤ −ws + √(ws² + 2R/T).
    let s = want.signum();
    let ws = s * w;
    let q = 2.0 * reservoir_j.max(0.0) / period_s;
    let root = (ws * ws + q).sqrt();
    // The two forms of the same root, each free of cancellation on its side.
    let lim = if ws <= 0.0 {
        root - ws
    } else {
        q / (ws + root)
    };
    s * want.abs().min(lim)
}

impl DriftLine {
    /// Books an applied sample's wave `w` (√W) and the sender's integral `w_int`
    /// (√W·s) through it, after `missed` samples that were never applied.
    #[inline]
    fn arrive(&mut self, period_s: f64, w: [f64; 3], w_int: [f64; 3], missed: u64) {
        for a in 0..3 {
            self.applied[a] += period_s * w[a];
        }
        if missed == 0 {
            return;
        }
        let m = missed as f64;
        for a in 0..3 {
            let lost = w_int[a] - self.applied[a];
            let new = lost - self.found[a];
            self.found[a] = lost;
            if missed <= WAVE_DRIFT_MAX_GAP {
                self.owed[a] += new;
                self.reservoir_j[a] += new * new / (2.0 * period_s * m);
            }
        }
    }

    /// The correction δ (√W) on top of the wave `w` applied this tick.
    #[inline]
    fn correct(&mut self, period_s: f64, mode: WaveCorrection, w: [f64; 3]) -> [f64; 3] {
        let mut d = [0.0; 3];
        if mode == WaveCorrection::Off {
            return d;
        }
        for a in 0..3 {
            if self.owed[a] == 0.0 {
                continue;
            }
            let want = self.owed[a] / (WAVE_DRIFT_TAU_TICKS * period_s);
            let delta = match mode {
                WaveCorrection::Uncapped => want,
                // Wait while the wave runs in the correction's direction by more
                // than half of it: the cross term 2·w·δ would then cost more than
                // δ² itself (module docs).
                _ if want.signum() * w[a] > 0.5 * want.abs() => 0.0,
                _ => cap(want, w[a], self.reservoir_j[a], period_s),
            };
            let extra = 0.5 * period_s * delta * (delta + 2.0 * w[a]);
            self.reservoir_j[a] -= extra;
            if mode == WaveCorrection::Capped {
                // Rounding only: the cap keeps `extra` within the reservoir.
                self.reservoir_j[a] = self.reservoir_j[a].max(0.0);
            }
            self.owed[a] -= period_s * delta;
            d[a] = delta;
        }
        d
    }
}

/// What a wave end applies at one tick, per axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WaveApplied {
    /// The forward wave the end's receiver applies, `u + δ_u`, √W.
    pub u: [f64; 3],
    /// The return wave the end's sender applies, `v + δ_v`, √W.
    pub v: [f64; 3],
    /// The sample's waves were zeroed ([`WaveIntake`]: not newer than the last one
    /// applied).
    pub zeroed: bool,
    /// The correction δ_u in `u`, √W (0.0 exactly with no miss).
    pub du: [f64; 3],
    /// The correction δ_v in `v`, √W.
    pub dv: [f64; 3],
}

/// One user's wave end: the [`WaveIntake`] rule (each sample's waves at most once)
/// and the drift correction of the two lines it receives on (`u` of the partner's
/// channel, `v` of its own). The one per-tick function for the partner's waves, run
/// by the offline loop, the replay and the client.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WaveEnd {
    intake: WaveIntake,
    mode: WaveCorrection,
    /// The forward line's bookkeeping.
    pub u: DriftLine,
    /// The return line's bookkeeping.
    pub v: DriftLine,
}

impl WaveEnd {
    /// An end at rest with correction `mode`.
    pub fn new(mode: WaveCorrection) -> WaveEnd {
        WaveEnd {
            mode,
            ..WaveEnd::default()
        }
    }

    /// The waves to apply at this tick from the sample of remote tick `src` (None: no
    /// sample yet) carrying `s`: the intake's rule, then the correction. With no
    /// miss so far the result's waves are `s.u`, `s.v` bit for bit and δ = 0.0.
    #[inline]
    pub fn take(&mut self, period_s: f64, src: Option<u64>, s: &WaveSample) -> WaveApplied {
        let (mut u, mut v, zeroed) = match self.intake.admit(src) {
            Some(missed) => {
                self.u.arrive(period_s, s.u, s.u_int, missed);
                self.v.arrive(period_s, s.v, s.v_int, missed);
                (s.u, s.v, false)
            }
            None => ([0.0; 3], [0.0; 3], self.intake.started()),
        };
        let du = self.u.correct(period_s, self.mode, u);
        let dv = self.v.correct(period_s, self.mode, v);
        for a in 0..3 {
            // Adding a zero δ would turn a −0.0 wave into +0.0: leave it.
            if du[a] != 0.0 {
                u[a] += du[a];
            }
            if dv[a] != 0.0 {
                v[a] += dv[a];
            }
        }
        WaveApplied {
            u,
            v,
            zeroed,
            du,
            dv,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: f64 = 0.001;

    /// A sender's samples of a given wave sequence.
    fn samples(w: &[f64]) -> Vec<WaveSample> {
        let mut ints = WaveIntegrals::default();
        w.iter()
            .map(|&x| ints.send(T, [x, 0.0, 0.0], [-x, 0.0, 0.0]))
            .collect()
    }

    #[test]
    fn with_no_miss_the_waves_pass_unchanged_and_nothing_is_owed() {
        let w: Vec<f64> = (0..500).map(|n| (n as f64 * 0.037).sin() * 0.3).collect();
        let s = samples(&w);
        let mut end = WaveEnd::new(WaveCorrection::Capped);
        for (t, x) in s.iter().enumerate() {
            let a = end.take(T, Some(t as u64), x);
            assert_eq!(a.u, x.u);
            assert_eq!(a.v, x.v);
            assert_eq!((a.du, a.dv), ([0.0; 3], [0.0; 3]));
        }
        assert_eq!(end.u.applied, s[499].u_int, "Û = U bit for bit");
        assert_eq!(end.u.owed, [0.0; 3]);
        assert_eq!(end.u.reservoir_j, [0.0; 3]);
    }

    /// A missed sample on a quiet line: its integral is restored and the energy the
    /// correction delivers stays within what the sample carried.
    #[test]
    fn a_lost_sample_is_restored_within_its_energy() {
        let mut w = vec![0.0; 400];
        w[10] = 0.5;
        let s = samples(&w);
        let mut end = WaveEnd::new(WaveCorrection::Capped);
        let mut delivered = 0.0;
        let mut restored = 0.0;
        for (t, x) in s.iter().enumerate() {
            // Sample 10 is held over (the intake zeroes the repeat of 9).
            let src = if t == 10 { 9 } else { t as u64 };
            let a = end.take(T, Some(src), &s[src as usize]);
            assert_eq!(a.zeroed, t == 10);
            delivered += 0.5 * T * a.u[0] * a.u[0];
            restored += T * a.du[0];
            let _ = x;
        }
        let entered = 0.5 * T * 0.25;
        assert!(
            delivered <= entered * (1.0 + 1e-12),
            "{delivered} > {entered}"
        );
        assert!(
            (restored - T * 0.5).abs() < 1e-3 * T * 0.5,
            "restored {restored} of {}",
            T * 0.5
        );
        assert!(end.u.reservoir_j[0] >= 0.0);
    }

    /// The cap binds: restoring a lost wave on top of a wave of the same sign costs
    /// more than the lost sample carried, so the capped end restores less than the
    /// uncapped one, and the uncapped one delivers more energy than entered.
    #[test]
    fn the_cap_keeps_the_line_passive_where_the_uncapped_correction_does_not() {
        let w = vec![0.4; 300];
        let s = samples(&w);
        let run = |mode| {
            let mut end = WaveEnd::new(mode);
            let (mut delivered, mut entered) = (0.0, 0.0);
            for t in 0..300u64 {
                entered += 0.5 * T * 0.16;
                let src = if t % 7 == 3 { t - 1 } else { t };
                let a = end.take(T, Some(src), &s[src as usize]);
                delivered += 0.5 * T * a.u[0] * a.u[0];
            }
            (delivered, entered, end.u.owed[0])
        };
        let (dc, ec, owed_c) = run(WaveCorrection::Capped);
        let (du, eu, owed_u) = run(WaveCorrection::Uncapped);
        assert!(dc <= ec * (1.0 + 1e-12), "capped: {dc} > {ec}");
        assert!(du > eu * (1.0 + 1e-3), "uncapped: {du} <= {eu}");
        assert!(owed_c.abs() > owed_u.abs(), "{owed_c} vs {owed_u}");
    }

    /// A gap longer than WAVE_DRIFT_MAX_GAP is an outage: nothing is owed or
    /// credited for it (restoring it would jolt the hand); one sample shorter is a
    /// miss and is restored.
    #[test]
    fn an_outage_is_dropped_and_a_miss_is_restored() {
        let w = vec![0.2; 200];
        let s = samples(&w);
        for (gap, owed) in [(WAVE_DRIFT_MAX_GAP + 1, false), (WAVE_DRIFT_MAX_GAP, true)] {
            let mut end = WaveEnd::new(WaveCorrection::Capped);
            end.take(T, Some(0), &s[0]);
            let next = gap + 1;
            end.take(T, Some(next), &s[next as usize]);
            assert_eq!(end.u.owed[0] != 0.0, owed, "gap {gap}");
            assert_eq!(end.u.reservoir_j[0] > 0.0, owed, "gap {gap}");
            assert!((end.u.found[0] - T * 0.2 * gap as f64).abs() < 1e-12);
        }
    }

    #[test]
    fn the_cap_is_the_largest_affordable_step() {
        for (want, w, r) in [(2.0, 0.5, 1e-4), (-2.0, 0.5, 1e-4), (0.1, -0.3, 0.0)] {
            let d = cap(want, w, r, T);
            let extra = 0.5 * T * d * (d + 2.0 * w);
            assert!(
                extra <= r * (1.0 + 1e-12) + 1e-18,
                "{want} {w} {r}: {extra}"
            );
            assert!(d.abs() <= want.abs() && d * want >= 0.0);
            if d.abs() < want.abs() {
                let more = d * 1.001;
                assert!(0.5 * T * more * (more + 2.0 * w) > r, "not the largest");
            }
        }
        // Against the wave the correction is free up to 2|w| even with no reservoir.
        assert!((cap(1.0, -0.3, 0.0, T) - 0.6).abs() < 1e-12);
    }
}
