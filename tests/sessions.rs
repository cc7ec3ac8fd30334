//! Issue #13, "Sessions": half-open sessions are cheap and expire, the session cap
//! holds, and a replayed Join never recreates a session. Spawns the real server and
//! speaks the wire protocol from plain UDP sockets. No timing assertions: deadlines
//! here are hang guards; what is asserted is what the server answered and recorded.
mod common;
use common::{cookie_for, spawn_server, stop_server, tmp};

use protocol::{
    decode, encode_into, Header, Join, Message, Packet, RejectReason, Sender, SlotRequest,
    SoftwareVersion,
};
use std::net::UdpSocket;
use std::time::{Duration, Instant};

/// A Join for session `sid` carrying the address cookie `cookie` ([`common::cookie_for`]).
fn join_bytes(sid: u64, slot: SlotRequest, cookie: &protocol::cookie::Cookie) -> Vec<u8> {
    let p = Packet::new(
        Header {
            sender: Sender::User1,
            session_id: sid,
            tick: 0,
            seq: 0,
            config_hash: 0,
        },
        Message::Join(Join {
            requested_slot: slot,
            token: cookie.to_vec(),
            client_version: SoftwareVersion::CURRENT,
            device: protocol::DeviceCaps::phantom(),
        }),
    );
    let mut b = vec![0u8; protocol::MAX_PACKET_LEN];
    let n = encode_into(&p, &mut b).unwrap();
    b.truncate(n);
    b
}

/// A server with default flags; HNET_SERVER_BIN measures another build (e.g. the
/// old one) with the same test.
fn spawn(out: &std::path::Path) -> (common::Proc, std::net::SocketAddr) {
    match std::env::var("HNET_SERVER_BIN") {
        Ok(b) => {
            let mut c = common::Proc(
                std::process::Command::new(b)
                    .args(["server", "--listen", "127.0.0.1:0", "--out"])
                    .arg(out)
                    .stdout(std::process::Stdio::piped())
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap(),
            );
            let a = common::listening_addr(&mut c.0);
            (c, a)
        }
        Err(_) => spawn_server(out, &[]),
    }
}

fn sock() -> UdpSocket {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    s
}

/// Packets received on `s` until `stop` says so or 20 s pass (hang guard).
fn recv_until(s: &UdpSocket, mut stop: impl FnMut(&Packet) -> bool) -> Vec<Packet> {
    let limit = Instant::now() + Duration::from_secs(20);
    let mut got = Vec::new();
    let mut buf = [0u8; 2048];
    while Instant::now() < limit {
        if let Ok(n) = s.recv(&mut buf) {
            if let Ok(p) = decode(&buf[..n]) {
                let done = stop(&p);
                got.push(p);
                if done {
                    break;
                }
            }
        }
    }
    got
}

fn is_welcome(p: &Packet) -> bool {
    matches!(p.message, Message::Welcome(_))
}

fn proc_status(pid: u32, key: &str) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    s.lines()
        .find_map(|l| l.strip_prefix(key))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap()
}

fn fds(pid: u32) -> u64 {
    std::fs::read_dir(format!("/proc/{pid}/fd"))
        .unwrap()
        .count() as u64
}

/// 100 half-open sessions (one Join each, no secret): memory, threads and fds they
/// cost, printed; a session has no thread of its own and costs at most 1 MiB.
#[test]
fn a_hundred_half_open_sessions_cost_no_threads_and_under_a_mib_each() {
    let out = tmp("sessions-cost");
    let (mut server, addr) = spawn(&out);
    let pid = server.0.id();
    let s = sock();
    let c = cookie_for(&s, addr, 1000);
    // One session first, so one-time allocations are not counted per session.
    let join = join_bytes(1000, SlotRequest::One, &c);
    s.send_to(&join, addr).unwrap();
    assert!(recv_until(&s, is_welcome).iter().any(is_welcome));
    let (rss0, thr0, fd0) = (
        proc_status(pid, "VmRSS:"),
        proc_status(pid, "Threads:"),
        fds(pid),
    );
    const N: u64 = 100;
    for sid in 1..=N {
        s.send_to(&join_bytes(sid, SlotRequest::One, &c), addr)
            .unwrap();
        let got = recv_until(&s, is_welcome);
        assert!(got.iter().any(is_welcome), "session {sid}: no Welcome");
    }
    let (rss1, thr1, fd1) = (
        proc_status(pid, "VmRSS:"),
        proc_status(pid, "Threads:"),
        fds(pid),
    );
    println!(
        "{N} half-open sessions: RSS {rss0} -> {rss1} KiB ({:.1} KiB/session), threads {thr0} -> {thr1}, fds {fd0} -> {fd1}",
        (rss1 as f64 - rss0 as f64) / N as f64
    );
    assert_eq!(thr1, thr0, "a session started a thread");
    assert!(
        fd1 - fd0 <= N,
        "more than one fd per session: {fd0} -> {fd1}"
    );
    assert!(
        rss1.saturating_sub(rss0) <= N * 1024,
        "more than 1 MiB per session: {rss0} -> {rss1} KiB"
    );
    stop_server(&mut server);
    let _ = std::fs::remove_dir_all(&out);
}

/// A session whose partner never comes expires after --join-timeout-ms: before
/// that, slot 1 is taken (refused); after it, user 1 is told (Leave Timeout), the
/// session's `session.json` says why, user 1's Join sent again gets that Leave again
/// (no second session), and a new user 1 gets the slot.
#[test]
fn a_session_that_never_starts_expires_and_frees_its_slot() {
    let out = tmp("sessions-expire");
    let (mut server, addr) = spawn_server(&out, &["--join-timeout-ms", "300"]);
    let a = sock();
    let b = sock();
    let (ca, cb) = (cookie_for(&a, addr, 5), cookie_for(&b, addr, 5));
    a.send_to(&join_bytes(5, SlotRequest::One, &ca), addr)
        .unwrap();
    assert!(recv_until(&a, is_welcome).iter().any(is_welcome));
    // Before the timeout: refused, slot taken.
    b.send_to(&join_bytes(5, SlotRequest::One, &cb), addr)
        .unwrap();
    let got = recv_until(&b, |p| matches!(p.message, Message::Reject(_)));
    let refused = got
        .iter()
        .any(|p| matches!(&p.message, Message::Reject(r) if r.reason == RejectReason::SlotTaken));
    // Either refused (the normal case), or the VM stalled past the timeout and the
    // session already expired; the expiry below is asserted either way.
    let leave = recv_until(&a, |p| matches!(p.message, Message::Leave(_)));
    assert!(
        leave.iter().any(|p| matches!(
            &p.message,
            Message::Leave(l) if l.reason == protocol::LeaveReason::Timeout
        )),
        "user 1 was not told that the session expired"
    );
    let json = out.join("session-5").join("session.json");
    let limit = Instant::now() + Duration::from_secs(20);
    while !json.exists() && Instant::now() < limit {
        std::thread::sleep(Duration::from_millis(20));
    }
    let text = std::fs::read_to_string(&json).unwrap();
    assert!(text.contains("\"end_reason\": \"Timeout\""), "{text}");
    assert!(text.contains("never started"), "{text}");
    // User 1's Join once more, as a retransmission that crossed the Leave: answered
    // with the Leave again, not with a Welcome into a second session 5.
    a.send_to(&join_bytes(5, SlotRequest::One, &ca), addr)
        .unwrap();
    let again = recv_until(&a, |p| matches!(p.message, Message::Leave(_)));
    assert!(
        again.iter().any(|p| matches!(
            &p.message,
            Message::Leave(l) if l.reason == protocol::LeaveReason::Timeout
        )),
        "the retransmitted Join was not answered with the Leave: {again:?}"
    );
    assert!(!again.iter().any(is_welcome), "{again:?}");
    assert!(!out.join("session-5.2").exists(), "a second session 5");
    // After the expiry the slot is free again (for another client).
    b.send_to(&join_bytes(5, SlotRequest::One, &cb), addr)
        .unwrap();
    assert!(
        recv_until(&b, is_welcome).iter().any(is_welcome),
        "the expired session still holds slot 1"
    );
    assert!(
        refused,
        "a second user 1 was not refused while the session lived"
    );
    stop_server(&mut server);
    let _ = std::fs::remove_dir_all(&out);
}

/// --max-sessions 3: the fourth session is refused SessionFull, a Join for an
/// existing session is still answered.
#[test]
fn the_session_cap_refuses_the_next_session_only() {
    let out = tmp("sessions-cap");
    let (mut server, addr) = spawn_server(&out, &["--max-sessions", "3"]);
    let s = sock();
    let c = cookie_for(&s, addr, 1);
    for sid in 1..=3 {
        s.send_to(&join_bytes(sid, SlotRequest::One, &c), addr)
            .unwrap();
        assert!(recv_until(&s, is_welcome).iter().any(is_welcome), "{sid}");
    }
    s.send_to(&join_bytes(4, SlotRequest::One, &c), addr)
        .unwrap();
    let got = recv_until(&s, |p| matches!(p.message, Message::Reject(_)));
    assert!(got.iter().any(|p| matches!(
        &p.message,
        Message::Reject(r) if r.reason == RejectReason::SessionFull
    )));
    let other = sock();
    let co = cookie_for(&other, addr, 2);
    other
        .send_to(&join_bytes(2, SlotRequest::Two, &co), addr)
        .unwrap();
    assert!(recv_until(&other, is_welcome).iter().any(is_welcome));
    stop_server(&mut server);
    let _ = std::fs::remove_dir_all(&out);
}

/// Without a secret, Rejects are rate-limited too: 1000 Joins with a wrong major
/// version get a few Rejects, not 1000 (the rest are counted as not sent). The Joins
/// carry a valid address cookie (without one they get only Retries: tests/cookie.rs).
#[test]
fn rejects_to_unverified_addresses_are_rate_limited() {
    let out = tmp("sessions-rejects");
    let (mut server, addr) = spawn(&out);
    let s = sock();
    let c = cookie_for(&s, addr, 3);
    let p = Packet::new(
        Header {
            sender: Sender::User1,
            session_id: 3,
            tick: 0,
            seq: 0,
            config_hash: 0,
        },
        Message::Join(Join {
            requested_slot: SlotRequest::One,
            token: c.to_vec(),
            client_version: SoftwareVersion {
                major: 99,
                ..SoftwareVersion::CURRENT
            },
            device: protocol::DeviceCaps::phantom(),
        }),
    );
    let mut b = vec![0u8; protocol::MAX_PACKET_LEN];
    let n = encode_into(&p, &mut b).unwrap();
    for _ in 0..1000 {
        s.send_to(&b[..n], addr).unwrap();
    }
    let (mut rejects, mut bytes) = (0, 0);
    let mut buf = [0u8; 2048];
    s.set_read_timeout(Some(Duration::from_millis(300)))
        .unwrap();
    while let Ok(k) = s.recv(&mut buf) {
        if matches!(decode(&buf[..k]).map(|p| p.message), Ok(Message::Reject(_))) {
            rejects += 1;
            bytes += k;
        }
    }
    let err = stop_server(&mut server);
    println!(
        "1000 bad Joins ({} B): {rejects} Rejects sent back ({bytes} B, reflection ratio {:.3})",
        1000 * n,
        bytes as f64 / (1000 * n) as f64
    );
    assert!(
        rejects >= 1,
        "no Reject at all: the budget is not a constant 0"
    );
    assert!(rejects < 1000, "every bad Join was answered");
    assert!(err.contains("reject not sent (rate limit)"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}
