//! Issue #14: the prediction of a netem run is made before the run, for the loop the
//! netem delays make (uplink u_i and downlink w_i from the mean delays), and `run`
//! refuses it, before anything is spawned, when it is not stable (unless
//! --allow-unstable). The offline model of the refused loop diverges; the accepted
//! one converges; in lockstep the netem delay is not in the loop and nothing is refused.

mod common;
use common::{bin, column, run_ok, tmp};
use std::process::Command;

/// The range (max − min, N) of user 1's C_x over ticks `from..to` of an offline run
/// with `u = w` (a converging run settles at its steady state, so its range falls).
fn offline_range(uw: &str, from: usize, to: usize) -> f64 {
    let dir = tmp(&format!("netem-guard-sim-{uw}"));
    run_ok(
        &[
            "simulate",
            "--period",
            "0.001",
            "--k",
            "10",
            "--ke",
            "1300",
            "--be",
            "33",
            "--uplink-ticks",
            uw,
            "--downlink-ticks",
            uw,
            "--ticks",
            "3000",
        ],
        &dir,
    );
    let c = column(&dir.join("user1.csv"), "C_x");
    let _ = std::fs::remove_dir_all(&dir);
    let w = &c[from..to];
    w.iter().fold(f64::MIN, |m, v| m.max(*v)) - w.iter().fold(f64::MAX, |m, v| m.min(*v))
}

#[test]
fn five_ms_each_way_diverges_offline_and_is_refused_before_the_run() {
    // The loop of 5 ms each way at 1 kHz with run's design diverges offline ...
    assert!(offline_range("5", 2500, 3000) > 100.0 * offline_range("5", 500, 1000));
    // ... so `run` predicts it unstable and refuses it; nothing is spawned or written.
    let dir = tmp("netem-guard-5ms");
    let out = Command::new(bin())
        .args([
            "run",
            "--netem-up",
            "delay 5ms",
            "--netem-down",
            "delay 5ms",
            "--duration",
            "1",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(
            "netem force path: refusing the session config: predicted unstable at d = 1 \
             with uplink [5, 5], downlink [5, 5] ticks (cross paths [11, 11])"
        ),
        "{err}"
    );
    assert!(!dir.exists(), "nothing may be written");
}

#[test]
fn one_ms_each_way_converges_offline_and_runs_predicted_with_its_force_path() {
    assert!(offline_range("1", 2500, 3000) < 1e-3 * offline_range("1", 0, 500));
    let dir = tmp("netem-guard-1ms");
    let out = Command::new(bin())
        .args([
            "run",
            "--netem-up",
            "delay 1ms",
            "--netem-down",
            "delay 1ms",
            "--duration",
            "1",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    // Real time on a shared VM: the run's outcome (stalls, safety stops) is not
    // asserted, only that it was predicted before and checked against that loop.
    assert!(
        text.contains("netem prediction (before the run): predicted stable at d = 1 with uplink [1, 1], downlink [1, 1] ticks"),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.join("force_path.json").exists());
    assert!(
        text.contains("predicted with the netem force path (uplink [1, 1], downlink [1, 1] ticks"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn netem_delay_in_lockstep_is_not_in_the_loop() {
    // The thesis preset is lockstep: 20 ms of delay only slows the run.
    let dir = tmp("netem-guard-lockstep");
    let text = run_ok(
        &[
            "run",
            "--preset",
            "thesis",
            "--duration",
            "2",
            "--netem-up",
            "delay 20ms",
            "--netem-down",
            "delay 20ms",
        ],
        &dir,
    );
    assert!(text.contains("netem delay in lockstep"), "{text}");
    assert!(!dir.join("force_path.json").exists());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("check.json")).unwrap()).unwrap();
    assert_eq!(v["predicted"], "stable", "{text}");
    assert_eq!(v["agree"], true, "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
