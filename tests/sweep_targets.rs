//! Where a sweep's runs go (issue #16): `sweep --server ADDR --server-out DIR` runs
//! every cell against an external, already running server (its config in every run,
//! each run checked), a grid that would vary the loop with `--server` is refused
//! before the first run, and `--via-proxy` carries each run's netem specs on
//! standalone `hapticnet netem` proxies whose impairment the run records. Real
//! binaries on 127.0.0.1:0, lockstep, so nothing depends on wall time.

mod common;
use common::{bin, listening_addr, tmp, wait_exit, Proc};
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// A lockstep server with the thesis preset but k = 12 N/m, be = 16 N·s/m (values
/// the sweep's own defaults do not have), 2 s per session.
fn external_server(out: &Path) -> (Proc, std::net::SocketAddr) {
    std::fs::create_dir_all(out).unwrap();
    let mut p = Proc(
        Command::new(bin())
            .args(["server", "--listen", "127.0.0.1:0", "--out"])
            .arg(out)
            .args([
                "--preset",
                "thesis",
                "--k",
                "12",
                "--be",
                "16",
                "--duration",
                "2",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let addr = listening_addr(&mut p.0);
    (p, addr)
}

fn sweep(args: &[&str], out: &Path) -> Output {
    Command::new(bin())
        .arg("sweep")
        .args(args)
        .arg("--out")
        .arg(out)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// sweep.csv as rows of column name → value.
fn rows(dir: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(dir.join("sweep.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    r.records()
        .map(|x| {
            let x = x.unwrap();
            h.iter()
                .zip(x.iter())
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect()
        })
        .collect()
}

fn sessions(server_out: &Path) -> usize {
    std::fs::read_dir(server_out)
        .map(|d| d.filter(|e| e.is_ok()).count())
        .unwrap_or(0)
}

#[test]
fn a_sweep_against_an_external_server_gives_complete_checked_runs() {
    let root = tmp("sweep-external");
    let sout = root.join("server");
    let (mut server, addr) = external_server(&sout);
    let sw = root.join("sweep");
    let o = sweep(
        &[
            "--server",
            &addr.to_string(),
            "--server-out",
            sout.to_str().unwrap(),
            "--repeat",
            "2",
            "--netem-up",
            "none;delay 1ms",
            "--via-proxy",
        ],
        &sw,
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    let rs = rows(&sw);
    assert_eq!(rs.len(), 4, "{t}");
    for r in &rs {
        assert_eq!(r["status"], "agree", "{r:?}");
        assert_eq!(r["complete"], "true", "{r:?}");
        assert_eq!(r["replay_holds"], "true", "{r:?}");
        // The server's loop, from each run's manifest, not the sweep's defaults
        // (k = 10, be = 17).
        assert_eq!((r["k"].as_str(), r["be"].as_str()), ("12", "16"), "{r:?}");
        assert_eq!(
            (r["mode"].as_str(), r["period_s"].as_str()),
            ("lockstep", "0.01")
        );
        assert_eq!(r["duration_s"], "2", "{r:?}");
        let check: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(sw.join(&r["dir"]).join("check.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(check["complete"], true);
        assert_eq!(check["replay"]["holds"], true);
    }
    // sweep.json too holds the server's loop once the runs told it.
    let specs: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sw.join("sweep.json")).unwrap()).unwrap();
    assert!(specs
        .as_array()
        .unwrap()
        .iter()
        .all(|s| s["k"] == 12.0 && s["be"] == 16.0));
    // Every run was a session of the one external server.
    assert_eq!(sessions(&sout), 4);
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(server.0.id() as i32, libc::SIGTERM) };
    assert!(wait_exit(&mut server.0, 30).is_some(), "server hangs");
}

/// The negative answer: with `--server` a loop axis (or a single loop value) is
/// refused before the first run: exit 8, no run directory, no session started.
#[test]
fn a_loop_axis_with_an_external_server_is_refused_before_the_first_run() {
    let root = tmp("sweep-external-refused");
    let sout = root.join("server");
    let (mut server, addr) = external_server(&sout);
    for (i, axis) in [
        ["--be", "10,12"],
        ["--delay", "2"],
        ["--profile", "step:1@300/step:-1@300"],
    ]
    .iter()
    .enumerate()
    {
        let sw = root.join(format!("sweep-{i}"));
        let o = sweep(
            &[
                "--server",
                &addr.to_string(),
                "--server-out",
                sout.to_str().unwrap(),
                axis[0],
                axis[1],
            ],
            &sw,
        );
        let t = text(&o);
        assert_eq!(o.status.code(), Some(8), "{t}");
        assert!(t.contains(axis[0]) && t.contains("nothing was run"), "{t}");
        assert!(!sw.join("runs").exists(), "{t}");
    }
    assert_eq!(sessions(&sout), 0, "a refused sweep started a session");
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(server.0.id() as i32, libc::SIGTERM) };
    assert!(wait_exit(&mut server.0, 30).is_some(), "server hangs");
}

/// A `--via-proxy` cell: the run's netem.json says the proxies impaired it, and the
/// proxies' statistics and event log (drops of the 10 % loss, the 1 ms delays) are
/// in its directory; the lockstep run still agrees and replays.
#[test]
fn a_via_proxy_cell_records_the_proxy_impairment() {
    let sw = tmp("sweep-via-proxy");
    let o = sweep(
        &[
            "--duration",
            "1",
            "--via-proxy",
            "--netem-up",
            "delay 1ms loss 10%",
            "--netem-down",
            "delay 1ms",
        ],
        &sw,
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    let r = &rows(&sw)[0];
    assert_eq!(r["status"], "agree", "{r:?}");
    let run = sw.join(&r["dir"]);
    let spec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("netem.json")).unwrap()).unwrap();
    assert_eq!(spec["via"], "proxy");
    assert_eq!(spec["user1"]["up"], "delay 1ms loss 10%");
    for u in [1, 2] {
        let stats = std::fs::read_to_string(run.join(format!("netem-user{u}.txt"))).unwrap();
        let up = stats.lines().find(|l| l.starts_with("up ")).unwrap();
        let dropped: u64 = up
            .split_whitespace()
            .find_map(|kv| kv.strip_prefix("dropped="))
            .unwrap()
            .parse()
            .unwrap();
        assert!(dropped > 0, "user {u}: no uplink loss recorded: {stats}");
        assert!(stats.contains("proxy clients=1"), "{stats}");
        let log = std::fs::read_to_string(run.join(format!("netem-user{u}.log"))).unwrap();
        assert!(log.contains("drop random"), "user {u}");
        assert!(log.contains("delay 1000000"), "user {u}");
    }
}
