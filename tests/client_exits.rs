//! Issue #13/#16: `hapticnet client` has one exit code per outcome
//! (`client/src/exit.rs`): a safety stop, a session that ended early and a refused
//! Join each get their own. Spawns the real server and clients; waits are hang
//! guards, the assertions are on exit codes and what the clients printed.
mod common;
use common::{bin, finish_client, spawn_client, spawn_server, stop_server, tmp, Proc};

use std::process::{Command, Stdio};

#[test]
fn a_safety_stop_exits_4_for_both_users() {
    let out = tmp("exit-safety");
    let (mut server, addr) = spawn_server(
        &out.join("server"),
        &["--mode", "lockstep", "--duration", "5"],
    );
    // Any motion is above this velocity limit: user 1 stops at once, and user 2 is
    // told by the server (Leave SafetyStop).
    let mut c1 = spawn_client(&addr, &out, &["--user", "1", "--velocity-limit", "1e-12"]);
    let mut c2 = spawn_client(&addr, &out, &["--user", "2"]);
    let (code1, err1) = finish_client(&mut c1);
    let (code2, err2) = finish_client(&mut c2);
    stop_server(&mut server);
    assert_eq!(code1, Some(client::exit::SAFETY_STOP.into()), "{err1}");
    assert_eq!(code2, Some(client::exit::SAFETY_STOP.into()), "{err2}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_session_that_expires_before_it_starts_exits_3_at_once() {
    let out = tmp("exit-expired");
    let (mut server, addr) = spawn_server(&out.join("server"), &["--join-timeout-ms", "300"]);
    // The partner never comes. The client's own join timeout is far away: it must
    // end on the server's Leave (before, it ignored it, joined the next session and
    // ended with "no answer" when its own 30 s ran out).
    let mut c1 = spawn_client(&addr, &out, &["--user", "1", "--join-timeout", "30"]);
    let (code, err) = finish_client(&mut c1);
    let server_err = stop_server(&mut server);
    assert_eq!(code, Some(client::exit::SESSION_ENDED.into()), "{err}");
    assert!(err.contains("ended before it started"), "{err}");
    assert!(err.contains("Timeout"), "{err}");
    // That it ended on this Leave (exit 3, the message above) is the point: before,
    // it joined the next session and ended with "no answer" 30 s later. And the
    // server opened exactly one session: a Join the client retransmitted just before
    // the Leave reached it, arriving after the expiry, is answered with the Leave
    // again instead of opening a second session (`server::ended`; before, one was
    // seen under load).
    let mut dirs: Vec<String> = std::fs::read_dir(out.join("server"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("session-"))
        .collect();
    dirs.sort();
    assert_eq!(dirs, ["session-1"], "{server_err}");
    assert_eq!(
        server_err
            .matches("(1, \"Timeout: session never started")
            .count(),
        1,
        "{server_err}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_refused_join_exits_5() {
    let out = tmp("exit-refused");
    let (mut server, addr) = spawn_server(&out.join("server"), &["--secret", "the right one"]);
    let mut c = Proc(
        Command::new(bin())
            .args(["client", "--server", &addr.to_string(), "--user", "1"])
            .args(["--secret", "a wrong one", "--join-timeout", "3", "--out"])
            .arg(&out)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let (code, err) = finish_client(&mut c);
    stop_server(&mut server);
    // The wrong secret's Join fails its tag at a verified address: an unauthenticated
    // Reject, which the client keeps as advisory until its join timeout, then exits
    // refused.
    assert_eq!(code, Some(client::exit::REFUSED.into()), "{err}");
    assert!(err.contains("Unauthorized"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}
