//! Issue #14: `predict --axes xyz` predicts every active axis with its own plant (the
//! loops `run --axes xyz`, the stability guard and `check` judge), each equal to the
//! single-axis prediction with that axis's plant; conflicting axis requests are errors.

mod common;
use std::process::Command;

fn predict(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(common::bin())
        .arg("predict")
        .args([
            "--k", "10", "--ke", "1300", "--be", "33", "--period", "0.001",
        ])
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn rho(v: &serde_json::Value) -> f64 {
    v["max_root_modulus"].as_f64().unwrap()
}

#[test]
fn every_axis_is_predicted_with_its_own_plant() {
    let (ok, out, err) = predict(&["--axes", "xyz", "--json"]);
    assert!(ok, "{err}");
    let all: Vec<serde_json::Value> = serde_json::from_str(&out).unwrap();
    let axes: Vec<&str> = all.iter().map(|v| v["axis"].as_str().unwrap()).collect();
    assert_eq!(axes, ["x", "y", "z"]);
    for (v, a) in all.iter().zip(["x", "y", "z"]) {
        let (ok, one, err) = predict(&["--plant", &format!("thesis-{a}"), "--json"]);
        assert!(ok, "{err}");
        let one: serde_json::Value = serde_json::from_str(&one).unwrap();
        assert_eq!(one["axis"], a);
        assert_eq!(rho(v).to_bits(), rho(&one).to_bits(), "axis {a}");
    }
    // The three plants differ, so one axis's loop standing in for another shows.
    assert!(rho(&all[0]) != rho(&all[1]) && rho(&all[1]) != rho(&all[2]));
    // The text form prints one summary per axis.
    let (ok, text, _) = predict(&["--axes", "xyz"]);
    assert!(ok);
    assert_eq!(text.matches("verdict: ").count(), 3, "{text}");
}

#[test]
fn conflicting_axis_requests_are_errors() {
    let (ok, _, err) = predict(&["--plant", "thesis-y", "--axis", "z"]);
    assert!(!ok);
    assert!(
        err.contains("--plant thesis-y is the y-axis plant but --axis z"),
        "{err}"
    );
    let (ok, _, err) = predict(&["--plant", "thesis-y", "--axes", "xyz"]);
    assert!(!ok);
    assert!(
        err.contains("--plant thesis-y is the y-axis plant"),
        "{err}"
    );
    let (ok, _, err) = predict(&["--axes", "xyz", "--axis", "y"]);
    assert!(!ok);
    assert!(err.contains("cannot be used with"), "{err}");
    let (ok, _, err) = predict(&["--axes", "xy"]);
    assert!(!ok);
    assert!(err.contains("expected x or xyz"), "{err}");
}
