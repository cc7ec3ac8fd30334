//! A session started by hand, as the README shows it: a server with the shared
//! defaults, two clients each with its own `--out`, and `check` over the three
//! directories as they are. Also: `server` and `run` host the same loop by default.

mod common;
use common::{bin, spawn_server, stop_server, tmp, wait_exit, Proc};
use std::path::Path;
use std::process::Command;

fn client(addr: std::net::SocketAddr, user: u8, out: &Path) -> Proc {
    Proc(
        Command::new(bin())
            .args(["client", "--server", &addr.to_string(), "--user"])
            .arg(user.to_string())
            .arg("--out")
            .arg(out)
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    )
}

fn check(dirs: &[&Path]) -> (i32, String) {
    let out = Command::new(bin())
        .arg("check")
        .args(dirs)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
    )
}

/// The manifest's loop config of a recorded run.
fn manifest_coupling(dir: &Path) -> (f64, f64, f64) {
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let c = &m["config"];
    (
        c["period_s"].as_f64().unwrap(),
        c["couplings"][0]["ke"].as_f64().unwrap(),
        c["couplings"][0]["be"].as_f64().unwrap(),
    )
}

#[test]
fn a_hand_started_session_is_checked_from_its_directories_as_they_are() {
    let root = tmp("hand-session");
    let (sdir, u1, u2) = (root.join("server"), root.join("u1"), root.join("u2"));
    // The shared defaults (1 kHz, the designed coupling), in lockstep for a
    // deterministic test.
    let (mut server, addr) = spawn_server(&sdir, &["--mode", "lockstep", "--duration", "0.6"]);
    let mut c1 = client(addr, 1, &u1);
    let mut c2 = client(addr, 2, &u2);
    for c in [&mut c1, &mut c2] {
        let st = wait_exit(&mut c.0, 120).expect("client finished");
        assert!(st.success(), "client exit {st}");
    }
    let session = sdir.join("session-1");
    let limit = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while !session.join("session.json").exists() && std::time::Instant::now() < limit {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let err = stop_server(&mut server);
    assert!(err.contains("server config: hosting T = 0.001 s"), "{err}");
    assert!(err.contains("server prediction:"), "{err}");

    let (code, text) = check(&[&u1, &u2, &session]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("agree"), "{text}");
    assert!(
        u1.join("check.json").is_file(),
        "results go to the first directory"
    );

    // Without the server's directory the run is incomplete (exit 4), never agree.
    let (code, text) = check(&[&u1, &u2]);
    assert_eq!(code, 4, "{text}");
    // A recording given twice is refused (exit 2), not guessed.
    let (code, text) = check(&[&u1, &u2, &session, &u2]);
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("user2.csv is in 2 directories"), "{text}");

    // The server hosted the coupling `run` designs, at 1 kHz.
    let (period, ke, be) = manifest_coupling(&u1);
    assert_eq!(period, 0.001);
    let out = Command::new(bin()).args(["predict"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let design = text.lines().next().unwrap_or_default().to_string();
    assert!(
        design.starts_with(&format!("design: Ke = {ke} N/m, be = {be} N·s/m")),
        "server hosted Ke = {ke}, be = {be}; predict's default: {design}"
    );
}

#[test]
fn every_loop_command_shares_the_defaults() {
    // predict, margin and simulate without flags use the same loop and coupling.
    let out = |args: &[&str]| {
        let o = Command::new(bin()).args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let first = |s: &str| s.lines().next().unwrap_or_default().to_string();
    let p = out(&["predict"]);
    let m = out(&["margin", "--to", "40"]);
    let dir = tmp("defaults-sim");
    let s = out(&["simulate", "--ticks", "10", "--out", dir.to_str().unwrap()]);
    assert!(first(&p).starts_with("design: "), "{p}");
    assert_eq!(first(&p), first(&m));
    assert_eq!(first(&p), first(&s));
    assert!(p.contains("T = 0.001 s"), "{p}");
    // A given coupling is not designed; the thesis preset is the thesis's loop.
    let g = out(&["predict", "--ke", "1", "--be", "17"]);
    assert!(!g.contains("design: "), "{g}");
    let t = out(&["predict", "--preset", "thesis"]);
    assert!(
        t.contains("T = 0.01 s") && t.contains("Ke = 1 N/m  be = 17 N·s/m"),
        "{t}"
    );
    assert!(t.contains("max |root| = 0.99942"), "{t}");
}
