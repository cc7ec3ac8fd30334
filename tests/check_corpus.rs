//! The labelled corpus of `check` (issue #15): real lockstep runs where a run can
//! produce the case, synthetic signals where it cannot, each asserting the observed
//! class, the agreement, `complete` and the exit code. Several answers are negative
//! (diverging, DISAGREE, FAILS, incomplete, undecided), so a check that always says
//! "agree" or "holds" fails here.

mod common;

use common::{bin, spawn_server, tmp, wait_exit, Proc};

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};

/// `hapticnet run ARGS --out DIR`: exit code, check.json, stdout.
fn run(args: &[&str], dir: &Path) -> (i32, Value, String) {
    let out = Command::new(bin())
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(dir)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let j = std::fs::read_to_string(dir.join("check.json"))
        .unwrap_or_else(|e| panic!("no check.json ({e}): {text}\n{err}"));
    (
        out.status.code().unwrap_or(-1),
        serde_json::from_str(&j).unwrap(),
        text,
    )
}

/// `hapticnet check DIR`: exit code, check.json, stdout.
fn check(dir: &Path) -> (i32, Value, String) {
    let out = Command::new(bin()).arg("check").arg(dir).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let j = std::fs::read_to_string(dir.join("check.json")).unwrap();
    (
        out.status.code().unwrap_or(-1),
        serde_json::from_str(&j).unwrap(),
        text,
    )
}

/// Asserts the four labels of a case.
fn labels(
    case: &str,
    (code, j, text): &(i32, Value, String),
    class: &str,
    agree: Option<bool>,
    complete: bool,
    exit: i32,
) {
    assert_eq!(j["observed"]["observed"], class, "{case}: {text}");
    assert_eq!(j["agree"].as_bool(), agree, "{case}: {text}");
    assert_eq!(j["complete"], complete, "{case}: {text}");
    assert_eq!(*code, exit, "{case}: {text}");
    assert_eq!(j["exit_code"], exit, "{case}: {text}");
}

const K30: [&str; 9] = [
    "--preset", "thesis", "--k", "30", "--ke", "1", "--delay", "1", "--be",
];

#[test]
fn stable_and_stable_with_late_input() {
    let dir = tmp("corpus-stable");
    let r = run(&["--preset", "thesis"], &dir);
    labels("stable", &r, "converging", Some(true), true, 0);
    assert!(r.2.contains("complete: yes"), "{}", r.2);
    let dir = tmp("corpus-stable-late");
    let r = run(
        &[
            "--preset",
            "thesis",
            "--profile1",
            "step:1@500",
            "--profile2",
            "step:-1@500",
        ],
        &dir,
    );
    labels("stable, late input", &r, "converging", Some(true), true, 0);
    assert_eq!(r.1["observed"]["window_start_tick"], 500);
}

/// `--axes xyz`: every active axis is replayed, predicted, classified and judged.
#[test]
fn every_active_axis_is_judged() {
    let dir = tmp("corpus-xyz");
    let r = run(
        &["--preset", "thesis", "--axes", "xyz", "--duration", "10"],
        &dir,
    );
    labels("xyz", &r, "converging", Some(true), true, 0);
    let axes = r.1["axes"].as_array().unwrap();
    assert_eq!(axes.len(), 3, "{}", r.2);
    for (a, name) in axes.iter().zip(["x", "y", "z"]) {
        assert_eq!(a["axis"], name);
        assert_eq!(a["observed"]["observed"], "converging", "{}", r.2);
        assert_eq!(a["agree"], true);
    }
    // Each axis has its own prediction (the plants differ per axis).
    assert_ne!(axes[0]["max_root_modulus"], axes[2]["max_root_modulus"]);
    assert!(r.2.contains("observed z: converging"), "{}", r.2);
}

/// ρ = 1.00325 at k = 30, Ke = 1, be = 15, d = 1; a small step keeps the force and
/// the passivity observer inside their limits for the whole 10 s.
#[test]
fn unstable_complete_run_diverges_and_agrees() {
    let dir = tmp("corpus-unstable");
    let mut a = K30.to_vec();
    a.extend([
        "15.0",
        "--duration",
        "10",
        "--allow-unstable",
        "--profile1",
        "step:0.1",
        "--profile2",
        "step:-0.1",
    ]);
    let r = run(&a, &dir);
    labels("unstable", &r, "diverging", Some(true), true, 0);
    assert!(r.1["observed"]["growth_factor"].as_f64().unwrap() >= 2.0);
    // Never saturated (0.1 N inputs): its rate is held against the realized one, and
    // matches it (observed 1.003235 against 1.003246 per tick).
    let axis = &r.1["axes"][0];
    assert!(axis["rate_saturated_at_tick"].is_null(), "{}", r.2);
    assert_eq!(axis["rate_check"]["matches"], true, "{}", r.2);
}

/// The flagship's run 0019 (k = 30, Ke = 1, be = 15.4, d = 1, 830 ticks): predicted
/// unstable (ρ = 1.01212), it diverges, and the force saturates at tick 185. The fits
/// stop at the clamp, so the late fit covers the early response (about ticks
/// 137–185) and reads 1.01363/tick; the rate tolerance called that inconsistent with
/// the realized rate and the run "disagreed" (3 of the flagship's 63 runs). The rate
/// of a fit that saturation cut short is not judged: the run agrees, and says why. (An unsaturated run's rate is still judged:
/// `unstable_complete_run_diverges_and_agrees`, and the rate-tolerance unit tests.)
#[test]
fn a_saturated_unstable_run_agrees_without_judging_its_rate() {
    let dir = tmp("corpus-saturated");
    let mut a = K30.to_vec();
    a.extend([
        "15.4",
        "--allow-unstable",
        "--po-threshold=inf",
        "--duration",
        "8.3",
    ]);
    let r = run(&a, &dir);
    labels("saturated", &r, "diverging", Some(true), true, 0);
    let axis = &r.1["axes"][0];
    assert!(axis["rate_saturated_at_tick"].as_u64().is_some(), "{}", r.2);
    assert!(axis["rate_check"].is_null(), "{}", r.2);
    assert!(
        r.2.contains("not held against the realized rate"),
        "{}",
        r.2
    );
}

/// A wave run whose fit is shorter than half a period of its realized mode
/// (`sim::check::min_rate_span_s`): `run --scheme wave --mode lockstep --duration 5`
/// converges as predicted; its 0.4 s fit reads the mode's phase as a slower rate
/// (0.97915 against 0.97483/tick, ratio 0.827), which disagreed before. Its rate is
/// not held, and the summary says why; the 3 s run of the same loop fits 0.63 s, and
/// its rate is held and matches (the rule is not a constant).
#[test]
fn a_fit_shorter_than_half_a_period_does_not_judge_the_rate() {
    let dir = tmp("corpus-wave-short-fit");
    let r = run(
        &["--scheme", "wave", "--mode", "lockstep", "--duration", "5"],
        &dir,
    );
    labels("wave 5 s", &r, "converging", Some(true), true, 0);
    let axis = &r.1["axes"][0];
    let need = axis["rate_span_needed_s"].as_f64().unwrap();
    assert!(
        axis["observed"]["fit_span_s"].as_f64().unwrap() < need,
        "{}",
        r.2
    );
    assert!(axis["rate_check"].is_null(), "{}", r.2);
    assert!(r.2.contains("less than half a period"), "{}", r.2);
    let dir = tmp("corpus-wave-long-fit");
    let r = run(
        &["--scheme", "wave", "--mode", "lockstep", "--duration", "3"],
        &dir,
    );
    labels("wave 3 s", &r, "converging", Some(true), true, 0);
    let axis = &r.1["axes"][0];
    assert!(axis["rate_span_needed_s"].is_null(), "{}", r.2);
    assert_eq!(axis["rate_check"]["matches"], true, "{}", r.2);
}

/// The issue's run: input from tick 300, the passivity observer stops it at tick
/// 875 of 1000. Before: "converging (floor)" and exit 0. Now: diverging, and the run
/// is incomplete (a safety stop), so the exit code is 6 (`check`'s 4, the safety stop
/// named) although the classes agree.
#[test]
fn unstable_with_late_input_ended_by_a_safety_stop() {
    let dir = tmp("corpus-unstable-late");
    let mut a = K30.to_vec();
    a.extend([
        "15.0",
        "--duration",
        "10",
        "--allow-unstable",
        "--profile1",
        "step:1@300",
        "--profile2",
        "step:-1@300",
    ]);
    let r = run(&a, &dir);
    // `run` names the reason: exit 6, a safety stop (`run_exit::SAFETY_STOP`); its
    // check.json keeps check's code for an incomplete run, 4.
    assert_eq!(r.0, 6, "{}", r.2);
    labels(
        "unstable, late input",
        &(4, r.1.clone(), r.2.clone()),
        "diverging",
        Some(true),
        false,
        4,
    );
    let reasons = r.1["completeness"]["reasons"].to_string();
    assert!(reasons.contains("safety stop"), "{reasons}");
    assert!(reasons.contains("truncated"), "{reasons}");
    assert_eq!(r.1["observed"]["window_start_tick"], 300);
    // `check` on the same directory says the same.
    labels(
        "unstable, late input (check)",
        &check(&dir),
        "diverging",
        Some(true),
        false,
        4,
    );
}

/// Nominal d = 1 at be = 14.8 is stable (ρ = 0.99933), but with tick jitter and
/// hold-last the loop that ran used 1- and 2-tick-old velocities and grew: the
/// check disagrees and names the loop that ran.
#[test]
fn jittered_run_whose_realized_loop_grows_disagrees() {
    let dir = tmp("corpus-jitter");
    let mut a = K30.to_vec();
    a.extend([
        "14.8",
        "--duration",
        "30",
        "--tick-jitter",
        "uniform:1",
        "--jitter-seed",
        "1",
        "--profile1",
        "step:0.1",
        "--profile2",
        "step:-0.1",
    ]);
    let r = run(&a, &dir);
    labels("jittered", &r, "diverging", Some(false), true, 1);
    assert_eq!(r.1["predicted"], "stable");
    assert!(
        r.2.contains("the loop that ran is not the predicted one"),
        "{}",
        r.2
    );
}

/// Copies the recording in `src` to a fresh `name` directory.
fn copy_run(src: &Path, name: &str) -> std::path::PathBuf {
    let d = tmp(name);
    std::fs::create_dir_all(&d).unwrap();
    for f in [
        "manifest.json",
        "user1.csv",
        "user2.csv",
        "server.csv",
        "session.json",
    ] {
        std::fs::copy(src.join(f), d.join(f)).unwrap();
    }
    d
}

/// Damaged copies of one good lockstep recording: truncated (with a partial last
/// line), empty, header-only, and one value changed by 1e-6 relative.
#[test]
fn damaged_recordings_are_incomplete_or_fail_the_replay() {
    let good = tmp("corpus-good");
    let r = run(&["--preset", "thesis", "--duration", "10"], &good);
    labels("good", &r, "converging", Some(true), true, 0);
    let text = std::fs::read_to_string(good.join("user1.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();

    let d = copy_run(&good, "corpus-truncated");
    let cut = lines[..429].join("\n") + "\n" + &lines[429][..10];
    std::fs::write(d.join("user1.csv"), cut).unwrap();
    let r = check(&d);
    assert_eq!(r.0, 4, "{}", r.2);
    assert_eq!(r.1["complete"], false);
    assert!(
        r.1["completeness"]["reasons"]
            .to_string()
            .contains("user1.csv: truncated, 428 of 1000 ticks"),
        "{}",
        r.2
    );

    for (name, content) in [
        ("empty", String::new()),
        ("header", lines[0].to_string() + "\n"),
    ] {
        let d = copy_run(&good, &format!("corpus-{name}"));
        std::fs::write(d.join("user2.csv"), content).unwrap();
        let r = check(&d);
        assert_eq!(r.0, 4, "{name}: {}", r.2);
        assert_eq!(r.1["complete"], false, "{name}");
        assert!(
            r.1["completeness"]["reasons"]
                .to_string()
                .contains("user2.csv: empty"),
            "{name}: {}",
            r.2
        );
        assert_eq!(r.1["observed"]["observed"], "undecided", "{name}: {}", r.2);
    }

    // One C_x value of user 1 changed by 1e-6 relative: the replay FAILS (exit 1).
    let d = copy_run(&good, "corpus-tampered");
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = header.iter().position(|h| *h == "C_x").unwrap();
    let mut out = vec![lines[0].to_string()];
    for (i, l) in lines.iter().enumerate().skip(1) {
        let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
        if i == 501 {
            let v: f64 = f[col].parse().unwrap();
            f[col] = format!("{:?}", v * (1.0 + 1e-6));
        }
        out.push(f.join(","));
    }
    std::fs::write(d.join("user1.csv"), out.join("\n") + "\n").unwrap();
    let r = check(&d);
    assert_eq!(r.0, 1, "{}", r.2);
    assert_eq!(r.1["replay"]["holds"], false);
    assert_eq!(r.1["status"], "replay_fails");
    assert_eq!(r.1["complete"], true);
    assert!(r.2.contains("replay: FAILS"), "{}", r.2);
    assert!(r.1["replay"]["worst"]
        .as_str()
        .unwrap()
        .contains("user1 tick 500 C_x"));

    // An unknown end reason in session.json is not complete.
    let d = copy_run(&good, "corpus-unknown-end");
    std::fs::write(
        d.join("session.json"),
        r#"{"end_reason": "ResyncAbandoned", "end_text": "new in a later version"}"#,
    )
    .unwrap();
    let r = check(&d);
    assert_eq!(r.0, 4, "{}", r.2);
    assert!(r.2.contains("ResyncAbandoned"), "{}", r.2);
    // No session.json at all: how the session ended is unknown.
    let d = copy_run(&good, "corpus-no-session");
    std::fs::remove_file(d.join("session.json")).unwrap();
    assert_eq!(check(&d).0, 4);

    // `run` refuses to record over it (stale files would become results).
    let out = Command::new(bin())
        .args(["run", "--preset", "thesis", "--out"])
        .arg(&good)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("already holds a recording"));
}

/// A client killed mid-run: the server ends the session with a peer timeout; the
/// recording replays, but the check calls it incomplete (exit 4).
#[test]
fn client_killed_mid_run_is_incomplete() {
    let dir = tmp("corpus-killed");
    let args = [
        "--peer-timeout-ms",
        "200",
        "--mode",
        "realtime",
        "--duration",
        "60",
        "--ke",
        "1050",
        "--be",
        "30",
    ];
    let (server, addr) = spawn_server(&dir.join("server"), &args);
    let addr = addr.to_string();
    let client = |u: &str| {
        Proc(
            Command::new(bin())
                .args(["client", "--server", &addr, "--user", u, "--out"])
                .arg(&dir)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        )
    };
    let mut c1 = client("1");
    let mut c2 = client("2");
    let u2 = dir.join("user2.csv");
    let limit = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while std::fs::read_to_string(&u2).map_or(0, |t| t.lines().count()) < 300 {
        assert!(std::time::Instant::now() < limit, "run never started");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    c2.0.kill().unwrap();
    c2.0.wait().unwrap();
    wait_exit(&mut c1.0, 30).expect("surviving client did not exit");
    let sdir = dir.join("server").join("session-1");
    let limit = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while !sdir.join("session.json").is_file() {
        assert!(std::time::Instant::now() < limit, "no session.json");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    for f in ["server.csv", "session.json"] {
        std::fs::copy(sdir.join(f), dir.join(f)).unwrap();
    }
    drop(server);
    let r = check(&dir);
    assert_eq!(r.0, 4, "{}", r.2);
    assert_eq!(r.1["complete"], false);
    assert!(r.2.contains("a peer timeout"), "{}", r.2);
}

/// The server killed in the middle of `run --server`: `run` exits 5 (a process
/// ended early), not 0. And `--server` with a loop flag is refused.
#[test]
fn run_exits_nonzero_when_its_server_is_killed_and_refuses_ignored_flags() {
    let dir = tmp("corpus-server-killed");
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::new(bin())
        .args(["run", "--server", "127.0.0.1:9", "--k", "30", "--out"])
        .arg(dir.join("refused"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--k would be ignored"), "{err}");

    // `run` spawns its own server; find it among run's children and kill it.
    let mut r = Proc(
        Command::new(bin())
            .args(["run", "--mode", "realtime", "--duration", "6", "--out"])
            .arg(dir.join("run"))
            .stdin(Stdio::null())
            // A file, not a pipe nobody reads while the run lasts.
            .stdout(std::fs::File::create(dir.join("run.txt")).unwrap())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let u1 = dir.join("run").join("user1.csv");
    let limit = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while std::fs::read_to_string(&u1).map_or(0, |t| t.lines().count()) < 300 {
        assert!(std::time::Instant::now() < limit, "run never started");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let pid = r.0.id();
    let children = std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children")).unwrap();
    let server_pid = children
        .split_whitespace()
        .find(|c| {
            std::fs::read(format!("/proc/{c}/cmdline"))
                .is_ok_and(|b| b.split(|&x| x == 0).nth(1) == Some(b"server".as_slice()))
        })
        .expect("run's server child");
    // SAFETY: kill(2) on the server process our own child spawned.
    unsafe { libc::kill(server_pid.parse().unwrap(), libc::SIGKILL) };
    let st = wait_exit(&mut r.0, 120).expect("run did not end after its server died");
    let text = std::fs::read_to_string(dir.join("run.txt")).unwrap();
    assert_eq!(st.code(), Some(5), "{text}");
    assert!(text.contains("run failed (exit 5)"), "{text}");
}

/// Synthetic signals for the cases a real lockstep run cannot produce on demand,
/// judged with the library's rule against a stated prediction.
mod synthetic {
    use sim::check::{classify, judge, ClassifyInput, Observed};
    use sim::stability::Verdict;

    fn decide(c: &[f64], period: f64, predicted: Verdict) -> (Observed, Option<bool>, u8) {
        let cl = vec![false; c.len()];
        let o = classify(ClassifyInput {
            c1: c,
            clamped: &cl,
            period_s: period,
            steady_state_n: None,
            dominant_freq_rad_s: 0.0,
            predicted_time_constant_s: f64::NAN,
            input_settled_tick: Some(0),
        });
        let j = judge(&[(predicted, o.observed)], true, true);
        (o.observed, j.agree, j.status.exit_code())
    }

    /// ρ = 1.001 per tick over 3000 ticks, predicted unstable: agree; a check that
    /// called it stable would disagree (exit 1).
    #[test]
    fn slow_growth() {
        let c: Vec<f64> = (0..3000)
            .map(|n| 1e-3 * 1.001f64.powi(n) * (0.05 * n as f64).sin())
            .collect();
        assert_eq!(
            decide(&c, 0.001, Verdict::Unstable),
            (Observed::Diverging, Some(true), 0)
        );
        assert_eq!(
            decide(&c, 0.001, Verdict::Stable),
            (Observed::Diverging, Some(false), 1)
        );
    }

    /// A large decaying transient plus a small mode growing ×403 over the run.
    #[test]
    fn transient_plus_growing_mode() {
        let n_all = 3000;
        let c: Vec<f64> = (0..n_all)
            .map(|n| {
                let t = n as f64 * 0.01;
                10.0 * (-3.0 * t).exp() * (3.0 * t).cos()
                    + 1e-6 * (403f64.ln() * n as f64 / n_all as f64).exp() * (0.3 * n as f64).sin()
            })
            .collect();
        assert_eq!(
            decide(&c, 0.01, Verdict::Unstable),
            (Observed::Diverging, Some(true), 0)
        );
    }

    /// A fast loop kicked every 131 ticks (held ticks of a real-time run): a
    /// disturbance-driven stationary floor, converging; the same kicks on a floor
    /// that grows ×1.8 are not converging (undecided, exit 3).
    #[test]
    fn disturbance_driven_stable_signal() {
        let sig = |growth: f64| {
            let (mut x, mut v) = (0.0f64, 0.0f64);
            (0..5000)
                .map(|n| {
                    let g = (growth.ln() * n as f64 / 5000.0).exp();
                    let kick = if n == 0 {
                        1.0
                    } else if n % 131 == 0 {
                        1e-3 * g
                    } else {
                        0.0
                    };
                    v += -0.02 * x - 0.2 * v + kick;
                    x += v;
                    1.0 + x
                })
                .collect::<Vec<f64>>()
        };
        assert_eq!(
            decide(&sig(1.0), 0.001, Verdict::Stable),
            (Observed::Converging, Some(true), 0)
        );
        let (o, agree, code) = decide(&sig(1.8), 0.001, Verdict::Stable);
        assert_ne!(o, Observed::Converging);
        assert_ne!(agree, Some(true));
        assert_ne!(code, 0);
    }
}
