//! Issue #12: the replay device (`--plant replay:DIR[:USER]`) plays a recorded hand's
//! force into the recording's plant: with the recording's coupling it reproduces the
//! recorded motion X; with another coupling it drives a new networked run that
//! `check` classifies, and the check can say "diverging". Real binaries, lockstep.
mod common;
use common::{bin, tmp};

use std::path::Path;
use std::process::Command;

/// The thesis loop at k = 30 N/m, Ke = 1 N/m (T = 0.01 s, d = 1), with late steps so
/// that the check can decide after the last change of the hand's force.
const LOOP: [&str; 8] = [
    "--preset",
    "thesis",
    "--k",
    "30",
    "--ke",
    "1",
    "--duration",
    "10",
];

fn hapticnet(args: &[&str], extra: &[&Path]) -> (Option<i32>, String) {
    let out = Command::new(bin()).args(args).args(extra).output().unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code(), text)
}

/// A column of a CSV as text (exact: the recorder writes round-trip decimals).
fn col(path: &Path, name: &str) -> Vec<String> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let i = r.headers().unwrap().iter().position(|h| h == name).unwrap();
    r.records().map(|row| row.unwrap()[i].to_string()).collect()
}

fn record(dir: &Path) {
    let mut args = vec!["run"];
    args.extend(LOOP);
    args.extend(["--be", "14.8", "--profile1", "step:0.8@20"]);
    args.extend(["--profile2", "step:-0.5@40", "--out"]);
    let (code, text) = hapticnet(&args, &[dir]);
    assert_eq!(code, Some(0), "{text}");
}

#[test]
fn the_replayed_hand_reproduces_x_and_drives_another_coupling_to_a_checked_run() {
    let base = tmp("replay-device");
    let rec = base.join("rec");
    record(&rec);
    let plant = format!("replay:{}", rec.display());

    // Offline, both hands, the recording's coupling: X of both users bit for bit.
    let sim = base.join("sim");
    let mut args = vec!["simulate", "--plant", &plant, "--preset", "thesis"];
    args.extend([
        "--k", "30", "--ke", "1", "--be", "14.8", "--ticks", "1000", "--out",
    ]);
    let (code, text) = hapticnet(&args, &[&sim]);
    assert_eq!(code, Some(0), "{text}");
    for u in ["user1.csv", "user2.csv"] {
        let (a, b) = (col(&rec.join(u), "X_x"), col(&sim.join(u), "X_x"));
        assert_eq!(a.len(), 1000);
        assert_eq!(a, b, "{u}: the replayed hand moved the device differently");
    }

    // Networked, user 1's hand, a damping beyond the d = 1 boundary (be 14.9):
    // the new run diverges, is stopped safely, and the check says so and agrees.
    let plant1 = format!("{plant}:1");
    let new = base.join("unstable");
    let mut args = vec!["run", "--plant", &plant1];
    args.extend(LOOP);
    args.extend(["--be", "16", "--allow-unstable", "--out"]);
    let (code, text) = hapticnet(&args, &[&new]);
    assert_eq!(code, Some(6), "{text}");
    assert!(text.contains("prediction: unstable"), "{text}");
    assert!(text.contains("observed: diverging"), "{text}");
    assert!(text.contains("prediction and observation agree"), "{text}");
    assert!(text.contains("replay: holds"), "{text}");
    // The hand is the recording's: user 1's R column is the recorded one.
    let (a, b) = (
        col(&rec.join("user1.csv"), "R_x"),
        col(&new.join("user1.csv"), "R_x"),
    );
    assert_eq!(a[..b.len().min(a.len())], b[..b.len().min(a.len())]);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_replay_at_another_period_or_of_a_missing_recording_is_a_clear_error() {
    let base = tmp("replay-device-bad");
    let rec = base.join("rec");
    record(&rec);
    let plant = format!("replay:{}", rec.display());
    let mut args = vec!["simulate", "--plant", &plant, "--period", "0.001"];
    args.extend(["--ke", "1", "--be", "14.8", "--out"]);
    let (code, text) = hapticnet(&args, &[&base.join("sim")]);
    assert_ne!(code, Some(0), "{text}");
    assert!(text.contains("replayed at its own period"), "{text}");
    let (code, text) = hapticnet(
        &[
            "simulate",
            "--plant",
            "replay:/nonexistent/run",
            "--ke",
            "1",
            "--be",
            "1",
        ],
        &[],
    );
    assert_ne!(code, Some(0), "{text}");
    assert!(text.contains("manifest.json"), "{text}");
    let _ = std::fs::remove_dir_all(&base);
}
