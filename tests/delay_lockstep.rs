//! Issue #14: a lockstep networked run at d = 20 ticks of a point the old f64 Jury
//! table refused (k = 30, Ke = 1, be = 5, T = 0.01): the certified prediction lets
//! it run, it converges, `check` agrees and the replay holds; and `margin` reports
//! the margin the roots put there.

mod common;
use common::{run_ok, tmp};

#[test]
fn lockstep_run_at_d20_converges_and_check_agrees() {
    let dir = tmp("delay20");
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
            "5",
            "--delay",
            "20",
            "--duration",
            "200",
        ],
        &dir,
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("check.json")).unwrap()).unwrap();
    assert_eq!(v["predicted"], "stable", "{text}");
    assert_eq!(v["observed"]["observed"], "converging", "{text}");
    assert_eq!(v["agree"], true, "{text}");
    assert_eq!(v["replay"]["holds"], true, "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn margin_of_runs_old_design_is_26_ticks() {
    let out = std::process::Command::new(common::bin())
        .args([
            "margin", "--k", "10", "--ke", "1050", "--be", "30", "--period", "0.001", "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["search"]["largest_stable"], 26, "{v}");
    assert_eq!(v["search"]["first_unstable"][0], 27, "{v}");
    assert!(v["rho_at_largest_stable"].as_f64().unwrap() < 1.0);
    assert!(v["rho_at_first_unstable"].as_f64().unwrap() > 1.0);
    // Force-path delays shrink it: 5 ms each way is unstable already at d = 1.
    let out = std::process::Command::new(common::bin())
        .args([
            "margin",
            "--k",
            "10",
            "--ke",
            "1050",
            "--be",
            "30",
            "--period",
            "0.001",
            "--uplink-ticks",
            "5",
            "--downlink-ticks",
            "5",
            "--json",
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        v["search"]["largest_stable"],
        serde_json::Value::Null,
        "{v}"
    );
}
