//! A wave channel whose samples come late or are lost (issue #12): with each sample's
//! waves applied at most once ([`WaveIntake`], zero on a tick with no new sample) the
//! channel's energy identity becomes an inequality, energy out ≤ energy in, on every
//! tick of every seeded case; the naive hold-last (the held sample's waves applied
//! again) generates energy in some of the same cases (the negative answer). The
//! drift correction ([`WaveEnd`] with the wave integrals) keeps that inequality and
//! removes most of the position drift the misses leave; uncapped it generates
//! energy, and switched off the drift stays (the negatives).

mod common;

use sim::netloop::client_step::CouplingState;
use sim::netloop::scheme::wave::{wave_receive, wave_send};
use sim::netloop::scheme::wave_drift::{WaveCorrection, WaveEnd, WaveIntegrals, WaveSample};
use sim::netloop::Coupling;

/// splitmix64, for the seeded arrivals and losses.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A seeded network for one direction: sample t arrives at t + d + J(t), J uniform on
/// 0..=jmax, and is lost with probability `loss`.
#[derive(Clone, Copy)]
struct Net {
    seed: u64,
    d: u64,
    jmax: u64,
    loss: f64,
}

impl Net {
    fn lost(&self, t: u64) -> bool {
        (mix(self.seed ^ mix(t)) >> 11) as f64 / (1u64 << 53) as f64 <= self.loss
    }

    fn arrival(&self, t: u64) -> u64 {
        t + self.d + mix(self.seed.rotate_left(17) ^ mix(t)) % (self.jmax + 1)
    }

    /// The newest sample that has arrived by tick n (hold-last's pick): None before
    /// the first.
    fn newest(&self, n: u64) -> Option<u64> {
        let top = n.checked_sub(self.d)?;
        (top.saturating_sub(self.jmax)..=top)
            .rev()
            .find(|&t| !self.lost(t) && self.arrival(t) <= n)
            .or_else(|| {
                (0..top.saturating_sub(self.jmax))
                    .rev()
                    .find(|&t| !self.lost(t))
            })
    }
}

/// How a user takes the partner's waves in [`run`].
#[derive(Clone, Copy, PartialEq)]
enum Rule {
    /// The held sample's waves applied again (hold-last, not passive).
    HoldLast,
    /// Each sample's waves at most once ([`WaveEnd`]), with this drift correction.
    Once(WaveCorrection),
}

/// What [`run`] measured.
struct Run {
    /// Per tick, the energy that entered the two channels through their four ports,
    /// `T·Σ (F_j·X_j + Y_i·ẋ_s)`, J.
    port_j: Vec<f64>,
    /// The energy that entered as waves, `(T/2)·Σ (u² + v²)` of every sample sent, J.
    waves_j: f64,
    /// The wave integral the drift correction restored, `T·Σ (|δ_u| + |δ_v|)` over
    /// both users, √W·s.
    restored: f64,
}

/// Runs both users' wave ends for `ticks` ticks over the networks `nets[i]` (the one
/// that carries user j's samples to user i) with the device velocities given by
/// `x(i, n)` (m/s) and `run`'s coupling.
fn run(nets: [Net; 2], rule: Rule, ticks: u64) -> Run {
    let b = 33.0;
    let t = 0.001;
    let c = Coupling {
        ke: 1300.0,
        be: 33.0,
    };
    let mut cs = [CouplingState::default(); 2];
    let mut ends = [WaveEnd::new(match rule {
        Rule::Once(m) => m,
        Rule::HoldLast => WaveCorrection::Off,
    }); 2];
    let mut ints = [WaveIntegrals::default(); 2];
    // The waves (and integrals) user i sent with its sample of each tick.
    let mut sent: [Vec<WaveSample>; 2] = [Vec::new(), Vec::new()];
    let x = |i: usize, n: u64| {
        let s = n as f64 * t;
        let w = [7.0, 11.0][i];
        [0.05 * (w * s).sin() + 0.02 * (3.1 * w * s).cos(), 0.0, 0.0]
    };
    let mut e = 0.0;
    let mut e_in = 0.0;
    let mut restored = 0.0;
    let mut trace = Vec::with_capacity(ticks as usize);
    for n in 0..ticks {
        let mut now = [WaveSample::default(); 2];
        for i in 0..2 {
            let src = nets[i].newest(n);
            let s = src.map_or(WaveSample::default(), |s| sent[1 - i][s as usize]);
            let (u, v) = match rule {
                Rule::HoldLast => (s.u, s.v),
                Rule::Once(_) => {
                    let a = ends[i].take(t, src, &s);
                    restored += t * (a.du[0].abs() + a.dv[0].abs());
                    (a.u, a.v)
                }
            };
            let xi = x(i, n);
            let (us, f) = wave_send(b, xi, v);
            let r = wave_receive(&mut cs[i], &c, t, b, xi, u);
            e += t * (f[0] * xi[0] + r.y[0] * r.xs[0]);
            e_in += 0.5 * t * (us[0] * us[0] + r.v[0] * r.v[0]);
            now[i] = ints[i].send(t, us, r.v);
        }
        sent[0].push(now[0]);
        sent[1].push(now[1]);
        trace.push(e);
    }
    Run {
        port_j: trace,
        waves_j: e_in,
        restored,
    }
}

/// The seeded cases: delays 1..40 ticks, jitter up to 0..12 ticks, losses 0..20 %.
fn cases() -> Vec<[Net; 2]> {
    (0..24u64)
        .map(|k| {
            let h = mix(k + 1000);
            let net = |dir: u64| Net {
                seed: mix(h ^ dir),
                d: 1 + h % 40,
                jmax: (h >> 8) % 13,
                loss: ((h >> 16) % 21) as f64 / 100.0,
            };
            [net(0), net(1)]
        })
        .collect()
}

#[test]
fn with_each_wave_applied_at_most_once_the_channel_never_generates_energy() {
    let mut worst = [f64::INFINITY; 2];
    let mut generating = [0; 2];
    let mut corrected = 0;
    for (k, nets) in cases().iter().enumerate() {
        for mode in [WaveCorrection::Off, WaveCorrection::Capped] {
            let r = run(*nets, Rule::Once(mode), 4000);
            let (e, e_in) = (&r.port_j, r.waves_j);
            assert!(
                e_in > 1e-3,
                "case {k}: the test drove the channel ({e_in} J)"
            );
            // Energy out ≤ energy in: what entered through the ports is never
            // negative (up to rounding, relative to the energy that went through),
            // with the drift correction as without it.
            let min = e.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(
                min >= -1e-9 * e_in,
                "case {k} {mode:?}: {min} J (of {e_in} J in)"
            );
            if mode == WaveCorrection::Capped && r.restored > 1e-3 {
                corrected += 1;
            }
        }
        // The negatives: holding the last sample's waves, and the correction
        // without its energy cap, generate energy.
        for (w, rule) in [Rule::HoldLast, Rule::Once(WaveCorrection::Uncapped)]
            .into_iter()
            .enumerate()
        {
            let e = run(*nets, rule, 4000).port_j;
            let nmin = e.iter().copied().fold(f64::INFINITY, f64::min);
            worst[w] = worst[w].min(nmin);
            if nmin < -1e-4 {
                generating[w] += 1;
            }
        }
    }
    // The capped correction did act (it is not a zero δ that passes trivially).
    assert!(corrected >= 20, "the correction acted in {corrected} cases");
    assert!(
        generating[0] >= 3,
        "hold-last generated energy in {} cases (worst {} J)",
        generating[0],
        worst[0]
    );
    assert!(
        generating[1] >= 20,
        "the uncapped correction generated energy in {} cases (worst {} J)",
        generating[1],
        worst[1]
    );
}

#[test]
fn without_losses_or_jitter_the_two_rules_are_the_same_loop() {
    let net = |seed| Net {
        seed,
        d: 7,
        jmax: 0,
        loss: 0.0,
    };
    let a = run([net(1), net(2)], Rule::Once(WaveCorrection::Capped), 2000);
    let b = run([net(1), net(2)], Rule::HoldLast, 2000);
    assert_eq!(a.port_j, b.port_j);
    assert_eq!(a.restored, 0.0);
}

/// The position drift (far end `∫ẋ_s` against the partner's delayed `∫X_j`): at a
/// constant delay a transient that returns to zero (measured at d = 30: 0.51 mm at
/// most, 1e-19 m after 20 s); with wave samples zeroed (one in ten of user 1's ticks
/// during the first second, 97 ticks, as a replayed schedule of held samples) and
/// the correction off, a permanent offset between the users (measured: 0.069 mm of
/// drift, 0.070 mm between the users' positions after 20 s, the negative); with the
/// drift correction (the default) both are back to rounding (measured 2.4e-15 m of
/// drift, 1.5e-15 m apart).
#[test]
fn zeroed_waves_leave_a_position_drift_that_the_wave_integral_corrects() {
    use sim::netloop::record::FLAG_WAVE_ZERO;
    use sim::netloop::replay::{replay, Schedule};
    use sim::netloop::scheme::wave::position_drift_m;
    use sim::netloop::scheme::Scheme;
    let d = 30;
    let c = common::run_design(d, Scheme::Wave { b_ns_per_m: 33.0 });
    let ticks = 20_000;
    let tr = sim::netloop::simulate(&c, ticks).unwrap();
    let drift = position_drift_m(c.period_s, &tr.user1, &tr.user2, d, 0);
    let peak = drift.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(peak > 1e-4, "the transient drifts ({peak} m)");
    assert!(
        drift[drift.len() - 1].abs() < 1e-6,
        "{}",
        drift[drift.len() - 1]
    );
    // Held samples (a playout miss holding the previous one) on user 1's side.
    let mut s = Schedule::nominal(&c, ticks);
    for n in (d + 10..1000).step_by(10) {
        s.users[0][n].xj_tick = s.users[0][n - 1].xj_tick;
    }
    let held = (d + 10..1000).step_by(10).count();
    let (off, gap_off, zeroed) = closed_loop_drift(&c, &s, WaveCorrection::Off);
    assert_eq!(zeroed, held);
    assert!(off[0].abs() > 1e-5, "{} m", off[0]);
    // It is an offset between the users' positions, not a transient.
    assert!(gap_off.abs() > 1e-5, "{gap_off} m");
    // The default replay is the corrected one.
    let lossy = replay(&c, &s).unwrap();
    let zeroed = lossy
        .user1
        .iter()
        .filter(|r| r.flags & FLAG_WAVE_ZERO != 0)
        .count();
    assert_eq!(zeroed, held);
    assert!(lossy.user1.iter().any(|r| r.wave_du[0] != 0.0));
    let (on, gap_on, _) = closed_loop_drift(&c, &s, WaveCorrection::Capped);
    assert!(on[0].abs() < 1e-9, "{} m", on[0]);
    assert!(gap_on.abs() < 1e-9, "{gap_on} m");
}

/// A closed-loop case: `run`'s design at delay `d` replayed on the nominal schedule
/// with playout misses: from tick `d + 5` to `until`, each user at each tick starts,
/// with probability `p`, a burst of `burst` ticks on which it holds the sample it
/// used before (the held ticks' waves are zeroed and the samples they skip are
/// lost for good, as behind a playout buffer that missed them).
fn missed_schedule(
    c: &sim::netloop::LoopConfig,
    ticks: u64,
    seed: u64,
    p: f64,
    burst: usize,
    until: usize,
) -> sim::netloop::replay::Schedule {
    let mut s = sim::netloop::replay::Schedule::nominal(c, ticks);
    for i in 0..2 {
        let mut n = c.delays[i] + 5;
        while n < until {
            let r =
                (mix(seed ^ mix((i as u64) << 40 | n as u64)) >> 11) as f64 / (1u64 << 53) as f64;
            if r < p {
                for k in n..n + burst {
                    s.users[i][k].xj_tick = s.users[i][n - 1].xj_tick;
                }
                n += burst + 1;
            } else {
                n += 1;
            }
        }
    }
    s
}

/// The drift at the end of a replayed closed-loop run, per user (m), and the users'
/// positions apart (m).
fn closed_loop_drift(
    c: &sim::netloop::LoopConfig,
    s: &sim::netloop::replay::Schedule,
    mode: WaveCorrection,
) -> ([f64; 2], f64, usize) {
    use sim::netloop::record::{UserRow, FLAG_WAVE_ZERO};
    use sim::netloop::scheme::wave::position_drift_m;
    let tr = sim::netloop::replay::replay_corrected(c, s, None, None, mode).unwrap();
    let end =
        |a: &[UserRow], b: &[UserRow], d| *position_drift_m(c.period_s, a, b, d, 0).last().unwrap();
    let pos = |rows: &[UserRow]| rows.iter().map(|r| r.x[0] * c.period_s).sum::<f64>();
    let zeroed = tr
        .user1
        .iter()
        .chain(&tr.user2)
        .filter(|r| r.flags & FLAG_WAVE_ZERO != 0)
        .count();
    (
        [
            end(&tr.user1, &tr.user2, c.delays[0]),
            end(&tr.user2, &tr.user1, c.delays[1]),
        ],
        pos(&tr.user1) - pos(&tr.user2),
        zeroed,
    )
}

/// A seeded closed-loop corpus (delays 1..40, bursts of 1..4 held samples started
/// on 2..10 % of each user's ticks over the first 2 s, 10 s runs): with the
/// correction off the drift stays (at least 0.05 mm at the end of every case, the
/// negative); with it, at most 1 % of that in every case (measured: below 5e-10 m,
/// 1e-6 of the uncorrected drift summed over the corpus). Without the
/// correction's wait (`wave_drift`: it does not spend on a wave of its own sign) the
/// worst case kept 13 % and this test fails.
#[test]
fn the_correction_removes_most_of_the_drift_over_a_seeded_corpus() {
    use sim::netloop::scheme::Scheme;
    let (mut sum_off, mut sum_on) = (0.0, 0.0);
    for k in 0..12u64 {
        let h = mix(k + 77);
        let d = 1 + (h % 40) as usize;
        let p = 0.02 + ((h >> 8) % 9) as f64 / 100.0;
        let burst = 1 + ((h >> 16) % 4) as usize;
        let c = common::run_design(d, Scheme::Wave { b_ns_per_m: 33.0 });
        let s = missed_schedule(&c, 10_000, h, p, burst, 2000);
        let (off, gap_off, zeroed) = closed_loop_drift(&c, &s, WaveCorrection::Off);
        let (on, gap_on, _) = closed_loop_drift(&c, &s, WaveCorrection::Capped);
        assert!(zeroed > 100, "case {k}: {zeroed} zeroed ticks");
        for u in 0..2 {
            assert!(off[u].abs() > 5e-5, "case {k} user {}: {} m", u + 1, off[u]);
            assert!(
                on[u].abs() <= 0.01 * off[u].abs(),
                "case {k} user {}: {} m against {} m",
                u + 1,
                on[u],
                off[u]
            );
            sum_off += off[u].abs();
            sum_on += on[u].abs();
        }
        assert!(
            gap_on.abs() <= 0.01 * gap_off.abs(),
            "case {k}: {gap_on} m vs {gap_off} m"
        );
    }
    assert!(sum_on <= 1e-3 * sum_off, "{sum_on} m of {sum_off} m");
}
