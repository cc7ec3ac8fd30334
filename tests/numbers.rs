//! Issue #13, "Numbers", through the real binary: NaN, ±inf, 1e300 and 1e-300 given
//! to predict, server and client, a huge plant coefficient, and a sweep grid that is
//! too large, each end with a clear error naming the limit: no hang (each command
//! runs under a hang guard), no panic (exit code 1 or 2, not 101). The default values
//! still work (the refusals are not a constant).
mod common;
use common::{bin, tmp, wait_exit, Proc};
use std::process::{Command, Stdio};

/// Runs `hapticnet ARGS` (60 s hang guard); returns (exit code, stderr).
fn run(args: &[&str]) -> (i32, String) {
    let mut p = Proc(
        Command::new(bin())
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let st = wait_exit(&mut p.0, 60).unwrap_or_else(|| panic!("{args:?} hangs"));
    let mut err = String::new();
    std::io::Read::read_to_string(p.0.stderr.as_mut().unwrap(), &mut err).unwrap();
    (st.code().unwrap_or(-1), err)
}

fn refused(args: &[&str], names: &[&str]) {
    let (code, err) = run(args);
    assert!(
        // 8: `run`'s and `sweep`'s code for a refused config.
        code == 1 || code == 2 || code == 8,
        "{args:?}: exit {code} (101 is a panic, -1 a signal): {err}"
    );
    for n in names {
        assert!(err.contains(n), "{args:?}: '{n}' not in: {err}");
    }
}

const PREDICT: [&str; 7] = ["predict", "--k", "10", "--ke", "1", "--be", "17"];

/// `predict` at the default point with `flag` set to `v` (replacing it if present).
fn predict_with(flag: &'static str, v: &'static str) -> Vec<&'static str> {
    let mut a = PREDICT.to_vec();
    match a.iter().position(|x| *x == flag) {
        Some(i) => a[i + 1] = v,
        None => a.extend([flag, v]),
    }
    a
}

#[test]
fn bad_numbers_to_predict_are_clear_errors() {
    assert_eq!(run(&PREDICT).0, 0, "the default point predicts");
    for (flag, v) in [
        ("--period", "1e300"),
        ("--period", "1e-300"),
        ("--ke", "1e300"),
        ("--ke", "1e-300"),
        ("--be", "1e300"),
        ("--k", "1e-300"),
    ] {
        refused(&predict_with(flag, v), &["range"]);
    }
    for v in ["nan", "inf", "-inf"] {
        let (code, err) = run(&predict_with("--period", v));
        assert!(code == 1 || code == 2, "--period {v}: exit {code}: {err}");
    }
    for plant in ["tf:1e308/1,2,3", "tf:1/1e-300,1", "tf:1/1,1e300"] {
        refused(&predict_with("--plant", plant), &["1e-12..=1e12"]);
    }
}

#[test]
fn bad_numbers_to_server_and_client_are_clear_errors() {
    let out = tmp("numbers-server");
    let o = out.to_str().unwrap();
    refused(
        &[
            "server",
            "--listen",
            "127.0.0.1:0",
            "--out",
            o,
            "--period",
            "1e300",
        ],
        &["period", "1e-5..=10"],
    );
    refused(
        &[
            "server",
            "--listen",
            "127.0.0.1:0",
            "--out",
            o,
            "--plant",
            "tf:1e308/1,2,3",
        ],
        &["1e-12..=1e12"],
    );
    refused(
        &[
            "client",
            "--server",
            "127.0.0.1:9",
            "--join-timeout",
            "1e30",
            "--out",
            o,
        ],
        &["--join-timeout", "3600"],
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_sweep_grid_that_is_too_large_is_refused_before_it_is_built() {
    let out = tmp("numbers-sweep");
    std::fs::create_dir_all(&out).unwrap();
    let f = out.join("huge.toml");
    std::fs::write(
        &f,
        "k = { from = 0.0, to = 99999.0, step = 1.0 }\nke = { from = 0.0, to = 99999.0, step = 1.0 }\n",
    )
    .unwrap();
    refused(
        &[
            "sweep",
            "--config",
            f.to_str().unwrap(),
            "--out",
            out.join("s").to_str().unwrap(),
        ],
        &["more than 10000 runs"],
    );
    let _ = std::fs::remove_dir_all(&out);
}
