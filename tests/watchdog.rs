//! The force watchdog end to end: user 2's process is stopped (SIGSTOP) for 300 ms in
//! a real-time run, far beyond the 50 ms trip time. The server withholds user 1's
//! downlinks while user 2 is silent, user 1's watchdog ramps its force to zero and
//! resumes when user 2 is back, the rows are flagged, and the recording still
//! replays exactly. No timing assertions: the stop is the cause, its length is far
//! from any threshold.
mod common;
use common::{bin, check_with_server_recording, column, spawn_server, stop_server, Proc};

use std::process::{Command, Stdio};

/// The degraded-row flag, from the model that writes it.
const FLAG_WATCHDOG: u64 = sim::netloop::record::FLAG_WATCHDOG as u64;

#[test]
fn stalled_peer_trips_the_watchdog_and_the_run_still_replays() {
    let dir = std::env::temp_dir().join(format!("hapticnet-wd-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let args = [
        "--secret",
        "wd-test",
        "--mode",
        "realtime",
        "--duration",
        "3",
    ];
    let (mut server, addr) = spawn_server(&dir.join("server"), &args);
    let addr = addr.to_string();
    let client = |u: &str| {
        Proc(
            Command::new(bin())
                .args([
                    "client", "--server", &addr, "--user", u, "--secret", "wd-test",
                ])
                .arg("--out")
                .arg(&dir)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap(),
        )
    };
    let mut c1 = client("1");
    let mut c2 = client("2");
    let u2 = dir.join("user2.csv");
    let limit = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while std::fs::read_to_string(&u2).map_or(0, |t| t.lines().count()) < 500 {
        assert!(std::time::Instant::now() < limit, "run never started");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let pid = c2.0.id() as i32;
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    std::thread::sleep(std::time::Duration::from_millis(300));
    unsafe { libc::kill(pid, libc::SIGCONT) };
    for c in [&mut c1, &mut c2] {
        let st = c.0.wait().unwrap();
        let mut err = String::new();
        std::io::Read::read_to_string(c.0.stderr.as_mut().unwrap(), &mut err).unwrap();
        assert!(st.success(), "client failed: {err}");
    }
    stop_server(&mut server);
    let text = check_with_server_recording(&dir, &dir.join("server"));
    let flags = column(&dir.join("user1.csv"), "flags");
    let tripped = flags
        .iter()
        .filter(|f| (**f as u64) & FLAG_WATCHDOG != 0)
        .count();
    assert!(tripped > 0, "user 1's watchdog never acted");
    let sflags = column(&dir.join("server.csv"), "flags");
    assert!(sflags.iter().any(|f| (*f as u64) & FLAG_WATCHDOG != 0));
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("server/session-1/session.json")).unwrap(),
    )
    .unwrap();
    assert!(
        summary["watchdog_transitions"].as_u64().unwrap() >= 2,
        "{summary}"
    );
    assert!(text.contains("replay: holds"), "{text}");
    println!("user 1 rows flagged by the watchdog: {tripped}");
}
