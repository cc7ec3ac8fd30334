//! End-to-end tests: the real binary, a server and two clients on 127.0.0.1:0.
//! No timing assertions: lockstep runs are compared tick by tick.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_hapticnet")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hapticnet-it-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs `hapticnet ARGS --out DIR`, asserts success, returns stdout.
fn run_ok(args: &[&str], dir: &Path) -> String {
    let out = Command::new(bin())
        .args(args)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{args:?}: {text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

/// One numeric column of a recorded CSV.
fn column(path: &Path, name: &str) -> Vec<f64> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    let i = h.iter().position(|c| c == name).unwrap();
    r.records()
        .map(|x| x.unwrap()[i].parse().unwrap())
        .collect()
}

#[test]
fn lockstep_thesis_preset_equals_offline_simulation_bit_for_bit() {
    let dir = tmp("thesis");
    let text = run_ok(&["run", "--preset", "thesis", "--duration", "5"], &dir);
    assert!(text.contains("replay: holds"), "{text}");
    // Independent offline simulation of the same loop.
    let sim_dir = dir.join("offline");
    run_ok(
        &[
            "simulate", "--k", "10", "--ke", "1", "--be", "17", "--ticks", "500",
        ],
        &sim_dir,
    );
    let net = column(&dir.join("user1.csv"), "C_x");
    let off = column(&sim_dir.join("user1.csv"), "C_x");
    assert_eq!(net.len(), 500);
    for (n, (a, b)) in net.iter().zip(&off).enumerate() {
        assert!(
            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
            "tick {n}: {a} vs {b}"
        );
        assert_eq!(a.to_bits(), b.to_bits(), "tick {n} not bit-identical");
    }
}

#[test]
fn lockstep_unstable_k30_d2_diverges_safely_and_agrees() {
    let dir = tmp("unstable");
    let text = run_ok(
        &[
            "run",
            "--preset",
            "thesis",
            "--k",
            "30",
            "--ke",
            "1",
            "--be",
            "14.8",
            "--delay",
            "2",
            "--duration",
            "20",
        ],
        &dir,
    );
    assert!(text.contains("prediction: unstable"), "{text}");
    assert!(text.contains("observed: diverging"), "{text}");
    assert!(text.contains("prediction and observation agree"), "{text}");
    assert!(text.contains("replay: holds"), "{text}");
    // Velocities stayed finite: the 8.5 N clamp and the safety stop kept the
    // diverging run from overflowing.
    for v in column(&dir.join("user1.csv"), "X_x") {
        assert!(v.is_finite());
    }
}

#[test]
fn client_without_server_fails_clearly_and_quickly() {
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = sock.local_addr().unwrap();
    drop(sock);
    let dir = tmp("noserver");
    let out = Command::new(bin())
        .args([
            "client",
            "--server",
            &addr.to_string(),
            "--join-timeout",
            "1",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no answer from server"), "{err}");
}

#[test]
fn bad_arguments_are_clear_errors() {
    for args in [
        vec![
            "predict", "--k", "1", "--ke", "1", "--be", "1", "--period", "-0.01",
        ],
        vec![
            "predict", "--k", "1", "--ke", "1", "--be", "1", "--plant", "nope",
        ],
        vec!["predict", "--k", "NaN", "--ke", "1", "--be", "1"],
        vec![
            "predict", "--k", "1", "--ke", "1", "--be", "1", "--delay", "-1",
        ],
        vec!["check", "/nonexistent/run"],
    ] {
        let out = Command::new(bin()).args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?}");
        assert!(!out.stderr.is_empty(), "{args:?}");
    }
}

#[test]
fn predict_json_has_the_documented_fields() {
    let out = Command::new(bin())
        .args(["predict", "--k", "1", "--ke", "322", "--be", "0", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["verdict"], "stable");
    assert!((v["max_root_modulus"].as_f64().unwrap() - 0.99998968).abs() < 1e-6);
    assert_eq!(v["char_poly"].as_array().unwrap().len(), 5);
    assert!(v["roots"]
        .as_array()
        .unwrap()
        .iter()
        .all(|r| r.as_array().unwrap().len() == 2));
    assert!(v["dominant_pole"].is_object());
}
