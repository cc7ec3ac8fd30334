//! Issue #14: the server's lockstep delay lines per user and direction (uplink u_i on
//! Y_i into the VE, downlink w_i on the VE force to user i). A lockstep run with them
//! equals the offline model with the same delays bit for bit, and its prediction (for
//! that loop) agrees with its observed class on both sides of the margin.
//!
//! The coupling is `run`'s design (k = 10, Ke = 1300, be = 33, T = 1 ms); `predict`
//! puts u = w = 2 at rho = 0.98722 (stable) and u = w = 3 at rho = 1.00373 (unstable).

mod common;
use common::{assert_bit_identical, bin, cells, run_ok, tmp};
use std::path::Path;
use std::process::Command;

const LOOP: [&str; 10] = [
    "--mode", "lockstep", "--period", "0.001", "--k", "10", "--ke", "1300", "--be", "33",
];

fn check_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("check.json")).unwrap()).unwrap()
}

#[test]
fn lockstep_with_per_direction_delay_lines_equals_offline_bit_for_bit() {
    // Different delays per user and direction, so a swapped index shows.
    let dir = tmp("fp-bits");
    let fp = ["--uplink-ticks", "2,1", "--downlink-ticks", "3,2"];
    let mut args = vec!["run"];
    args.extend(LOOP);
    args.extend(fp);
    args.extend(["--duration", "1.5"]);
    let text = run_ok(&args, &dir);
    assert!(text.contains("replay: holds"), "{text}");
    assert!(
        text.contains("predicted with the server's lockstep delay lines (uplink [2, 1], downlink [3, 2] ticks)"),
        "{text}"
    );
    let off = dir.join("offline");
    let mut sim = vec![
        "simulate", "--period", "0.001", "--k", "10", "--ke", "1300", "--be", "33",
    ];
    sim.extend(fp);
    sim.extend(["--ticks", "1500"]);
    run_ok(&sim, &off);
    for f in ["user1.csv", "user2.csv", "server.csv"] {
        assert_bit_identical(&dir, &off, f, 1500);
    }
    // The lines really are in the loop: the offline model without them differs.
    let plain = dir.join("plain");
    run_ok(
        &[
            "simulate", "--period", "0.001", "--k", "10", "--ke", "1300", "--be", "33", "--ticks",
            "1500",
        ],
        &plain,
    );
    let c = |d: &Path| common::column(&d.join("user1.csv"), "C_x");
    assert_ne!(c(&dir), c(&plain));
    // The cross paths are 1 + u_j + w_i = 5 for both users here.
    let get = |row: &[(String, String)], name: &str| -> Option<u64> {
        row.iter().find(|(c, _)| c == name)?.1.parse().ok()
    };
    let ages: Vec<u64> = cells(&dir.join("user1.csv"))
        .iter()
        .filter_map(|row| Some(get(row, "tick")? - get(row, "xj_tick_x")?))
        .collect();
    assert_eq!(ages.len(), 1500 - 5);
    assert!(ages.iter().all(|&a| a == 5), "{ages:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn prediction_agrees_with_observation_on_both_sides_of_the_margin() {
    // Stable side: u = w = 2.
    let dir = tmp("fp-stable");
    let mut args = vec!["run"];
    args.extend(LOOP);
    args.extend([
        "--uplink-ticks",
        "2",
        "--downlink-ticks",
        "2",
        "--duration",
        "3",
    ]);
    let text = run_ok(&args, &dir);
    let v = check_json(&dir);
    assert_eq!(v["predicted"], "stable", "{text}");
    assert_eq!(v["observed"]["observed"], "converging", "{text}");
    assert_eq!(v["agree"], true, "{text}");
    assert_eq!(v["replay"]["holds"], true, "{text}");
    let _ = std::fs::remove_dir_all(&dir);

    // Unstable side: u = w = 3 is refused before anything runs ...
    let dir = tmp("fp-unstable");
    let mut args = vec!["run"];
    args.extend(LOOP);
    args.extend([
        "--uplink-ticks",
        "3",
        "--downlink-ticks",
        "3",
        "--duration",
        "3",
    ]);
    let out = Command::new(bin())
        .args(&args)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("predicted unstable at d = 1 with uplink [3, 3], downlink [3, 3] ticks"),
        "{err}"
    );
    assert!(!dir.join("user1.csv").exists(), "nothing may run");
    // ... and with --allow-unstable it diverges, as predicted: a safety stop (run's
    // exit 6; the check itself calls the run incomplete, exit 4 in check.json).
    let out = Command::new(bin())
        .args(&args)
        .arg("--allow-unstable")
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(out.status.code(), Some(6), "{text}");
    let v = check_json(&dir);
    assert_eq!(v["exit_code"], 4, "{text}");
    assert_eq!(v["predicted"], "unstable", "{text}");
    assert_eq!(v["observed"]["observed"], "diverging", "{text}");
    assert_eq!(v["agree"], true, "{text}");
    assert_eq!(v["replay"]["holds"], true, "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn delay_lines_are_refused_in_real_time() {
    let dir = tmp("fp-realtime");
    let out = Command::new(bin())
        .args([
            "run",
            "--mode",
            "realtime",
            "--uplink-ticks",
            "2",
            "--duration",
            "1",
        ])
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("lockstep run"), "{err}");
    assert!(!dir.join("user1.csv").exists());
}
