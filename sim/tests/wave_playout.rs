//! The wave scheme behind a playout buffer (issue #12): with tick-domain jitter and a
//! buffer that makes the delay constant (D ≥ d + Jmax) the offline loop carries the
//! waves with the velocity sample and equals a constant-delay wave run at D bit for
//! bit; the recording replays; what the model cannot cover (hold-last, D too small) is
//! refused with the reason.

mod common;
use sim::netloop::config::ConfigError;
use sim::netloop::jitter::{JitterDist, JitterPolicy, TickJitter};
use sim::netloop::record::FLAG_WAVE_ZERO;
use sim::netloop::scheme::{Scheme, SchemeError};
use sim::netloop::{simulate, LoopConfig};

const WAVE: Scheme = Scheme::Wave { b_ns_per_m: 33.0 };

/// `run`'s design at nominal delay `d` with the wave scheme and `jitter`.
fn jittered(d: usize, dist: JitterDist, policy: JitterPolicy, seed: u64) -> LoopConfig {
    let mut c = common::run_design(d, WAVE);
    c.jitter = Some(TickJitter { dist, seed, policy });
    c
}

#[test]
fn a_wave_run_behind_a_playout_buffer_equals_a_constant_delay_run_at_d_bit_for_bit() {
    let cases = [
        (1, JitterDist::Uniform { max_ticks: 2 }, 3, 7),
        (
            5,
            JitterDist::HalfNormal {
                sigma_ticks: 2.0,
                max_ticks: 6,
            },
            11,
            3,
        ),
        (20, JitterDist::Uniform { max_ticks: 8 }, 30, 99),
    ];
    for (d, dist, big_d, seed) in cases {
        let c = jittered(d, dist, JitterPolicy::Playout { delay_ticks: big_d }, seed);
        let tr = simulate(&c, 6000).unwrap();
        let constant = simulate(&common::run_design(big_d as usize, WAVE), 6000).unwrap();
        assert_eq!(tr, constant, "d = {d}, D = {big_d}");
        assert!(tr.user1.iter().all(|r| r.flags & FLAG_WAVE_ZERO == 0));
        // The prediction is made at d = D.
        assert_eq!(c.prediction_config().delays, [big_d as usize; 2]);
        // The jitter is real: the same draws under hold-last would vary the delay
        // (the raw loop runs them), and the wave run is not the raw one.
        let mut raw = c.clone();
        raw.scheme = Scheme::Raw;
        raw.jitter.as_mut().unwrap().policy = JitterPolicy::HoldLast;
        let rr = simulate(&raw, 200).unwrap();
        let ages: Vec<u64> = rr.user1[40..]
            .iter()
            .map(|r| r.tick - r.xj_tick.unwrap())
            .collect();
        assert!(ages.iter().any(|&a| a != d as u64), "d = {d}: no jitter");
    }
}

#[test]
fn a_jittered_wave_run_replays_bit_for_bit_and_not_as_the_raw_loop() {
    use sim::netloop::replay::{replay, Schedule};
    let c = jittered(
        4,
        JitterDist::Uniform { max_ticks: 5 },
        JitterPolicy::Playout { delay_ticks: 9 },
        5,
    );
    let tr = simulate(&c, 3000).unwrap();
    let sched = Schedule::from_rows(&tr.user1, &tr.user2, &tr.server);
    assert_eq!(replay(&c, &sched).unwrap(), tr);
    let mut raw = c.clone();
    raw.scheme = Scheme::Raw;
    let rep = sim::check::check_replay(&raw, &tr.user1, &tr.user2, &tr.server, 0.0).unwrap();
    assert!(!rep.holds);
}

#[test]
fn the_wave_scheme_refuses_jitter_its_model_does_not_cover() {
    let dist = JitterDist::Uniform { max_ticks: 2 };
    let hold = jittered(1, dist, JitterPolicy::HoldLast, 1);
    assert_eq!(
        hold.validate(),
        Err(ConfigError::Scheme(SchemeError::WaveHoldLast))
    );
    let short = jittered(1, dist, JitterPolicy::Playout { delay_ticks: 2 }, 1);
    let e = short.validate().unwrap_err();
    assert_eq!(
        e,
        ConfigError::Scheme(SchemeError::WavePlayoutTooShort {
            playout: 2,
            needed: 3
        })
    );
    assert!(e.to_string().contains("D >= d + Jmax = 3"), "{e}");
    // D = d + Jmax is enough; the raw loop takes the short buffer (its late samples
    // are held, a heuristic it states).
    assert!(
        jittered(1, dist, JitterPolicy::Playout { delay_ticks: 3 }, 1)
            .validate()
            .is_ok()
    );
    let mut raw = short.clone();
    raw.scheme = Scheme::Raw;
    assert!(raw.validate().is_ok());
}

/// `check` holds a wave run with misses to its drift correction: the replayed rows
/// of a schedule with held samples check against themselves; with one recorded δ
/// changed, or replayed with the correction off (as a recording from before the
/// correction is), they do not (the negatives).
#[test]
fn the_check_compares_the_recorded_drift_correction() {
    use sim::check::{check_replay, check_replay_corrected};
    use sim::netloop::replay::{replay, Schedule};
    use sim::netloop::scheme::wave_drift::WaveCorrection;
    let c = common::run_design(7, WAVE);
    let mut s = Schedule::nominal(&c, 3000);
    for n in (20..600).step_by(13) {
        s.users[1][n].xj_tick = s.users[1][n - 1].xj_tick;
    }
    let tr = replay(&c, &s).unwrap();
    let k = tr
        .user2
        .iter()
        .position(|r| r.wave_du[0] != 0.0)
        .expect("a correction was applied");
    let rep = check_replay(&c, &tr.user1, &tr.user2, &tr.server, 0.0).unwrap();
    assert!(rep.holds, "{rep:?}");
    let mut bad = tr.user2.clone();
    bad[k].wave_du[0] *= 1.5;
    let rep = check_replay(&c, &tr.user1, &bad, &tr.server, 0.0).unwrap();
    assert!(!rep.holds);
    assert!(rep.worst.contains("wave_du_x"), "{}", rep.worst);
    let off = check_replay_corrected(
        &c,
        None,
        None,
        WaveCorrection::Off,
        &tr.user1,
        &tr.user2,
        &tr.server,
        0.0,
    )
    .unwrap();
    assert!(!off.holds);
}
