//! Issue #12: a real-time wave session behind a playout buffer, its uplinks through
//! the project's seeded netem model with jitter. No timing assertions: the test
//! asserts on the check's classes and on the recorded ticks and flags.

mod common;
use common::{column, tmp};
use sim::netloop::record::{FLAG_PLAYOUT_LATE, FLAG_SKIPPED, FLAG_WAVE_ZERO};

/// `run --scheme wave --playout 4 --netem-up "delay 2ms 1ms"` for 5 s: the samples
/// travel 1 to 3 ms plus the relay, so some miss a 4-tick buffer. The replay holds
/// (the at-most-once wave rule is reproduced from the recorded ticks), `check`
/// predicts at the buffer's delay D = 4 whatever the netem force path, and the
/// prediction (stable) and the observed class (converging) agree. In the recording
/// every tick that applied zero waves had missed the buffer, and the ticks whose
/// waves were applied used strictly newer samples each time. The wave drift
/// correction acted, and the position drift it leaves at the end is under 1 % of
/// what the replay of the same schedule with the correction off leaves (measured:
/// 8e-10 m against 0.48 mm; the negative is that replay). Completeness is not
/// asserted (when this test was written a last uplink reordered behind its Leave could
/// leave `server.csv` a tick short; the server now runs those ticks,
/// `server/tests/session_ticks.rs`).
#[test]
fn a_realtime_wave_run_behind_a_playout_buffer_through_netem_jitter_replays_and_agrees() {
    let dir = tmp("wave-rt-playout");
    let out = std::process::Command::new(common::bin())
        .args([
            "run",
            "--mode",
            "realtime",
            "--duration",
            "5",
            "--scheme",
            "wave",
            "--playout",
            "4",
            "--netem-up",
            "delay 2ms 1ms",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("check.json")).unwrap()).unwrap();
    assert_eq!(j["replay"]["holds"], true, "{text}");
    assert_eq!(j["predicted"], "stable", "{text}");
    assert_eq!(j["observed"]["observed"], "converging", "{text}");
    assert_eq!(j["agree"], true, "{text}");
    assert!(
        text.contains("behind the playout buffer the cross path is [4, 4] ticks (D = 4)"),
        "{text}"
    );
    let mut zeroed_total = 0;
    for f in ["user1.csv", "user2.csv"] {
        let p = dir.join(f);
        let flags = column(&p, "flags");
        let src = column(&p, "xj_tick_x");
        let mut last_applied = -1.0;
        for (n, (fl, s)) in flags.iter().zip(&src).enumerate() {
            let fl = *fl as u32;
            if fl & FLAG_SKIPPED != 0 || *s < 0.0 {
                continue;
            }
            if fl & FLAG_WAVE_ZERO != 0 {
                zeroed_total += 1;
                assert!(
                    fl & FLAG_PLAYOUT_LATE != 0,
                    "{f} tick {n}: zeroed, not late"
                );
                assert!(*s <= last_applied, "{f} tick {n}: a new sample zeroed");
            } else {
                assert!(*s > last_applied, "{f} tick {n}: sample {s} applied again");
                last_applied = *s;
            }
        }
    }
    assert!(zeroed_total > 0, "no sample missed the buffer: {text}");
    // The drift correction acted (the replay that held reproduced its δ), and the
    // position drift it leaves is a fraction of what the same schedule leaves with
    // the correction off (replayed from the recording).
    let du = column(&dir.join("user1.csv"), "wave_du_x");
    let dv = column(&dir.join("user2.csv"), "wave_dv_x");
    assert!(
        du.iter().chain(&dv).any(|d| *d != 0.0),
        "no correction applied: {text}"
    );
    let (on, off) = drift_with_and_without_correction(&dir);
    for u in 0..2 {
        assert!(
            on[u].abs() <= 0.01 * off[u].abs() + 1e-7,
            "user {}: drift {} m corrected, {} m without: {text}",
            u + 1,
            on[u],
            off[u]
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The position drift at the end of the recorded run in `dir` (per user, m, at the
/// playout delay), and that of the replay of its schedule with the drift correction
/// off.
fn drift_with_and_without_correction(dir: &std::path::Path) -> ([f64; 2], [f64; 2]) {
    use sim::netloop::record::{ServerRow, UserRow};
    use sim::netloop::replay::{replay_corrected, Schedule};
    use sim::netloop::scheme::wave::position_drift_m;
    use sim::netloop::scheme::wave_drift::WaveCorrection;
    let man: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let cfg: sim::netloop::LoopConfig = serde_json::from_value(man["config"].clone()).unwrap();
    let wd = serde_json::from_value(man["watchdog"].clone()).ok();
    let shaping = serde_json::from_value(man["device_shaping"].clone()).ok();
    let u1: Vec<UserRow> = recorder::read_rows(&dir.join("user1.csv"), cfg.axes).unwrap();
    let u2: Vec<UserRow> = recorder::read_rows(&dir.join("user2.csv"), cfg.axes).unwrap();
    let sv: Vec<ServerRow> = recorder::read_rows(&dir.join("server.csv"), cfg.axes).unwrap();
    let n = u1.len().min(u2.len()).min(sv.len());
    let mut sched = Schedule::from_rows(&u1[..n], &u2[..n], &sv[..n]);
    for s in &mut sched.server {
        for t in [&mut s.x1_tick, &mut s.x2_tick] {
            if t.is_some_and(|t| t >= n as u64) {
                *t = None;
            }
        }
    }
    let off = replay_corrected(&cfg, &sched, wd, shaping, WaveCorrection::Off).unwrap();
    let d = cfg.effective_delays();
    let end = |a: &[UserRow], b: &[UserRow], d: usize| {
        *position_drift_m(cfg.period_s, a, b, d, 0).last().unwrap()
    };
    (
        [end(&u1[..n], &u2[..n], d[0]), end(&u2[..n], &u1[..n], d[1])],
        [
            end(&off.user1, &off.user2, d[0]),
            end(&off.user2, &off.user1, d[1]),
        ],
    )
}
