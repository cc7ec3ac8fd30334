//! `hapticnet sweep` as a delay study uses it (issue #16): a grid refused before its
//! first run, a delay-only sweep with its boundary and delay plot, repeats with the
//! per-cell fraction converged, and a boundary statement that says "no boundary"
//! where nothing changes.

mod common;
use common::{bin, run_ok, tmp};
use std::process::Command;

/// `sweep ARGS --out DIR` expected to be refused: (stderr, exit code).
fn refused(args: &[&str], dir: &std::path::Path) -> (String, Option<i32>) {
    let o = Command::new(bin())
        .args(args)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    (
        String::from_utf8_lossy(&o.stderr).into_owned(),
        o.status.code(),
    )
}

#[test]
fn a_grid_run_would_refuse_is_refused_before_its_first_run() {
    for (args, needle) in [
        // The second netem spec is a typo: it used to fail only when its run started.
        (
            vec!["sweep", "--netem-up", "delay 2ms;bogus", "--duration", "2"],
            "unknown keyword 'bogus'",
        ),
        // run's own session check: tick jitter is a lockstep experiment.
        (
            vec![
                "sweep",
                "--mode",
                "realtime",
                "--tick-jitter",
                "none;uniform:2",
                "--duration",
                "2",
            ],
            "--tick-jitter is a lockstep experiment",
        ),
        // A profile axis entry must name both users' profiles.
        (vec!["sweep", "--profile", "step:1"], "expected P1/P2"),
    ] {
        let dir = tmp("sweep-refused");
        let (err, code) = refused(&args, &dir);
        // 8: a refused config (run's and sweep's code), not 2 (an error).
        assert_eq!(code, Some(8), "{args:?}: {err}");
        assert!(err.contains("nothing was run"), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(
            !dir.join("runs").exists(),
            "{args:?}: a run directory was made"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    // "none" is no impairment, accepted next to a real spec: both runs go.
    let dir = tmp("sweep-none");
    let text = run_ok(
        &[
            "sweep",
            "--k",
            "30",
            "--ke",
            "1",
            "--be",
            "12.6",
            "--netem-up",
            "none;loss 1%",
            "--duration",
            "5",
        ],
        &dir,
    );
    assert!(text.contains("2 runs: 2 agree"), "{text}");
    assert!(
        text.contains("netem up"),
        "the varied netem axis is named: {text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_delay_only_sweep_states_its_boundary_and_draws_a_delay_plot() {
    let dir = tmp("sweep-delay");
    // k = 30, Ke = 1, be = 14.8: stable at d = 1, unstable from d = 2 (the thesis
    // pick without a margin). d = 1, 2, 4: an uneven list.
    let text = run_ok(
        &[
            "sweep",
            "--k",
            "30",
            "--ke",
            "1",
            "--be",
            "14.8",
            "--delay",
            "1,2,4",
            "--duration",
            "20",
        ],
        &dir,
    );
    assert!(text.contains("3 runs: 3 agree"), "{text}");
    assert!(
        text.contains("predicted boundary at d = 1.5000 (stable below, unstable above)"),
        "{text}"
    );
    assert!(
        text.contains("converging at d = 1, diverging from d = 2"),
        "{text}"
    );
    assert!(text.contains("brackets the predicted boundary"), "{text}");
    for f in ["delay.png", "delay.svg", "map.png", "map.svg"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    // sweep.csv: the time constants, effective delays and miss rate per run.
    let mut r = csv::Reader::from_path(dir.join("sweep.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    for (row, d) in rows.iter().zip([1.0, 2.0, 4.0]) {
        let mean: f64 = row[col("delay_mean_u1_ticks")].parse().unwrap();
        assert!((mean - d).abs() < 0.01, "effective delay {mean} at d = {d}");
        let tau: f64 = row[col("tau_predicted_s")].parse().unwrap();
        assert!(tau > 0.0);
        assert_eq!(&row[col("miss_rate")], "0", "lockstep has no deadlines");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn repeats_give_each_cell_its_fraction_converged_and_no_false_boundary() {
    let dir = tmp("sweep-repeat");
    let text = run_ok(
        &[
            "sweep",
            "--k",
            "30",
            "--ke",
            "1",
            "--be",
            "12.6,12.8",
            "--delay",
            "1",
            "--repeat",
            "2",
            "--duration",
            "20",
        ],
        &dir,
    );
    assert!(text.contains("4 runs: 4 agree"), "{text}");
    assert!(text.contains("be 12.6: 2 of 2 converged (1.00)"), "{text}");
    assert!(text.contains("be 12.8: 2 of 2 converged (1.00)"), "{text}");
    // Both be values stable and converging: no boundary, and no "does not bracket".
    assert!(
        text.contains("no boundary in be = 12.6..12.8: predicted stable throughout, observed converging throughout — they agree"),
        "{text}"
    );
    assert!(!text.contains("do not match"), "{text}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["cells"].as_array().unwrap().len(), 2);
    assert_eq!(s["cells"][0]["runs"], 2);
    // Each repeat gets its own impairment seed.
    let mut r = csv::Reader::from_path(dir.join("sweep.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let i = h.iter().position(|c| c == "netem_seed").unwrap();
    let mut seeds: Vec<String> = r.records().map(|x| x.unwrap()[i].to_string()).collect();
    seeds.sort();
    seeds.dedup();
    assert_eq!(seeds.len(), 4);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The size of a run directory's files, bytes (recursively).
fn size(p: &std::path::Path) -> u64 {
    std::fs::read_dir(p)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                size(&e.path())
            } else {
                e.metadata().unwrap().len()
            }
        })
        .sum()
}

#[test]
fn keep_summary_leaves_small_run_directories_and_keep_all_the_recordings() {
    let args = [
        "sweep",
        "--k",
        "30",
        "--ke",
        "1",
        "--be",
        "12.2,12.6",
        "--delay",
        "2",
        "--duration",
        "20",
    ];
    let dir = tmp("sweep-keep-summary");
    let mut a = args.to_vec();
    a.extend(["--keep", "summary"]);
    let text = run_ok(&a, &dir);
    assert!(text.contains("2 runs: 2 agree"), "{text}");
    for r in ["0000", "0001"] {
        let run = dir.join("runs").join(r);
        for f in ["manifest.json", "check.json", "session.json"] {
            assert!(run.join(f).is_file(), "{r}/{f} missing");
        }
        for f in ["user1.csv", "user2.csv", "server.csv", "server", "plot.png"] {
            assert!(!run.join(f).exists(), "{r}/{f} kept under --keep summary");
        }
        let n = size(&run);
        assert!(n < 64 * 1024, "{r}: {n} bytes under --keep summary");
    }
    for row in 0..2 {
        assert_eq!(sweep_row(&dir, row)["recording"], "summary", "run {row}");
    }
    // --keep all: every recording, and server.csv once (moved, not copied).
    let all = tmp("sweep-keep-all");
    let mut a = args.to_vec();
    a.extend(["--keep", "all"]);
    run_ok(&a, &all);
    let run = all.join("runs").join("0000");
    for f in ["user1.csv", "user2.csv", "server.csv", "plot.png"] {
        assert!(run.join(f).is_file(), "{f} missing under --keep all");
    }
    assert!(
        !run.join("server")
            .join("session-1")
            .join("server.csv")
            .exists(),
        "server.csv stored twice"
    );
    assert!(size(&run) > 64 * 1024);
    for d in [dir, all] {
        let _ = std::fs::remove_dir_all(&d);
    }
}

/// The columns of `sweep.csv` by name, for run `row`.
fn sweep_row(dir: &std::path::Path, row: usize) -> std::collections::HashMap<String, String> {
    let mut r = csv::Reader::from_path(dir.join("sweep.csv")).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let rec = r.records().nth(row).unwrap().unwrap();
    h.into_iter().zip(rec.iter().map(String::from)).collect()
}

/// `sweep --uplink-ticks/--downlink-ticks` (issue #14): every run gets the server's
/// force-path delay lines, and is predicted with them. At `run`'s design (k = 10,
/// Ke = 1300, be = 33, T = 1 ms, d = 1) u = w = 2 is stable and u = w = 3 is not; each
/// sweep's one run is predicted, observed and checked on its own side. In real time
/// the flags are refused before the first run (the network is the force path there).
#[test]
fn a_sweep_runs_and_predicts_its_force_path_delays() {
    let base = [
        "sweep",
        "--mode",
        "lockstep",
        "--period",
        "0.001",
        "--k",
        "10",
        "--ke",
        "1300",
        "--be",
        "33",
        "--delay",
        "1",
        "--duration",
        "3",
    ];
    for (ticks, predicted, observed) in [
        ("2", "stable", "converging"),
        ("3", "unstable", "diverging"),
    ] {
        let dir = tmp(&format!("sweep-force-path-{ticks}"));
        let mut args = base.to_vec();
        args.extend(["--uplink-ticks", ticks, "--downlink-ticks", ticks]);
        let text = run_ok(&args, &dir);
        let row = sweep_row(&dir, 0);
        assert_eq!(row["predicted"], predicted, "{text}");
        assert_eq!(row["observed"], observed, "{text}");
        assert_eq!(row["agree"], "true", "{text}");
        assert_eq!(row["replay_holds"], "true", "{text}");
        assert_eq!(row["uplink_ticks"], format!("{ticks},{ticks}"));
        assert_eq!(row["downlink_ticks"], format!("{ticks},{ticks}"));
        let _ = std::fs::remove_dir_all(&dir);
    }
    // Without the force path the same run is predicted stable: the delay lines, not
    // the config, made the u = w = 3 run unstable.
    let dir = tmp("sweep-force-path-0");
    let text = run_ok(&base, &dir);
    assert_eq!(sweep_row(&dir, 0)["predicted"], "stable", "{text}");
    let _ = std::fs::remove_dir_all(&dir);
    // Real time: refused before anything runs.
    let dir = tmp("sweep-force-path-rt");
    let (err, code) = refused(
        &[
            "sweep",
            "--mode",
            "realtime",
            "--uplink-ticks",
            "2",
            "--duration",
            "2",
        ],
        &dir,
    );
    assert_ne!(code, Some(0), "{err}");
    assert!(err.contains("lockstep"), "{err}");
    assert!(!dir.join("runs").exists(), "nothing may run");
}
