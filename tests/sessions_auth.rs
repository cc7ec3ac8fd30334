//! Issue #13 with a session secret: a Join captured and replayed (or retransmitted)
//! after its session ended never recreates the session but gets its Leave again (a
//! fresh Join still works), and SIGTERM of the
//! server sends every user an authenticated Shutdown. Real server, hand-made
//! authenticated clients ([`client::auth_link::AuthLink`]). No timing assertions.
mod common;
use common::{spawn_server, stop_server, tmp};

use client::auth_link::AuthLink;
use protocol::auth::Secret;
use protocol::{
    encode_into, Header, Join, LeaveReason, Message, Packet, Sender, SlotRequest, SoftwareVersion,
};
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

const SECRET: &str = "sessions-auth-test-secret";

fn link(n: u8) -> AuthLink {
    AuthLink::new(Secret::new(SECRET.as_bytes().to_vec()).unwrap(), [n; 16])
}

/// The sealed Join of `l` for session `sid`, carrying the address cookie of the
/// socket it is sent from ([`common::cookie_for`]).
fn sealed_join(
    l: &AuthLink,
    sid: u64,
    slot: SlotRequest,
    cookie: &protocol::cookie::Cookie,
) -> Vec<u8> {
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
            token: l.token(Some(cookie)),
            client_version: SoftwareVersion::CURRENT,
            device: protocol::DeviceCaps::phantom(),
        }),
    );
    let mut b = vec![0u8; protocol::MAX_PACKET_LEN + 64];
    let n = encode_into(&p, &mut b).unwrap();
    let n = l.seal_join(&mut b, n).unwrap();
    b.truncate(n);
    b
}

fn sock() -> UdpSocket {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    s
}

/// Authentic packets for `l` on `s` until `stop` or `secs` seconds (hang guard).
fn recv_auth(
    s: &UdpSocket,
    l: &mut AuthLink,
    secs: u64,
    mut stop: impl FnMut(&Packet) -> bool,
) -> Vec<Packet> {
    let limit = Instant::now() + Duration::from_secs(secs);
    let mut got = Vec::new();
    let mut buf = [0u8; 2048];
    while Instant::now() < limit {
        if let Ok(n) = s.recv(&mut buf) {
            if let Ok(p) = l.open(&buf[..n]) {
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

fn welcome(p: &Packet) -> bool {
    matches!(p.message, Message::Welcome(_))
}

fn leave(why: LeaveReason) -> impl Fn(&Packet) -> bool {
    move |p| matches!(&p.message, Message::Leave(l) if l.reason == why)
}

fn server(out: &std::path::Path, extra: &[&str]) -> (common::Proc, SocketAddr) {
    let mut args = vec!["--secret", SECRET];
    args.extend_from_slice(extra);
    // HNET_SERVER_BIN: run the same test against another build (e.g. the old one).
    if let Ok(b) = std::env::var("HNET_SERVER_BIN") {
        let mut c = common::Proc(
            std::process::Command::new(b)
                .args(["server", "--listen", "127.0.0.1:0", "--out"])
                .arg(out)
                .args(&args)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap(),
        );
        let a = common::listening_addr(&mut c.0);
        return (c, a);
    }
    spawn_server(out, &args)
}

/// A Join sent again after its session ended, from its own address with its nonce:
/// a client's retransmission that crossed the Leave, or a captured Join replayed from
/// a spoofed source (the two are the same bytes). Within the window after the end
/// (`server::ended`) it gets the session's Leave again, sealed with that slot's keys,
/// and never a Welcome; a fresh Join (a new nonce) opens a new session.
#[test]
fn a_join_replayed_after_its_session_ended_gets_its_leave_again_a_fresh_one_joins() {
    let out = tmp("auth-replay");
    let (mut srv, addr) = server(&out, &["--join-timeout-ms", "200"]);
    let s = sock();
    let mut l = link(1);
    let join = sealed_join(&l, 9, SlotRequest::One, &common::cookie_for(&s, addr, 9));
    s.send_to(&join, addr).unwrap();
    assert!(recv_auth(&s, &mut l, 20, welcome).iter().any(welcome));
    // The session never starts and expires; user 1 is told, authenticated.
    let got = recv_auth(&s, &mut l, 20, leave(LeaveReason::Timeout));
    assert!(got.iter().any(leave(LeaveReason::Timeout)), "{got:?}");
    let json = out.join("session-9").join("session.json");
    let limit = Instant::now() + Duration::from_secs(20);
    while !json.exists() && Instant::now() < limit {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(json.exists());
    // The same Join again, from its own address (within the cookie's life): the Leave
    // again, which verifies under the ended slot's keys (a fresh seq), no Welcome.
    s.send_to(&join, addr).unwrap();
    let again = recv_auth(&s, &mut l, 20, leave(LeaveReason::Timeout));
    assert!(
        again.iter().any(leave(LeaveReason::Timeout)),
        "not answered with the session's Leave: {again:?}"
    );
    assert!(!again.iter().any(welcome), "welcomed again: {again:?}");
    // From another address its cookie does not verify: only a Retry comes back.
    let attacker = sock();
    attacker.send_to(&join, addr).unwrap();
    let mut fresh_link_for_attacker = link(1);
    let answered = recv_auth(&attacker, &mut fresh_link_for_attacker, 1, welcome);
    assert!(
        answered
            .iter()
            .all(|p| matches!(p.message, protocol::Message::Retry(_))),
        "a replayed Join from another address got more than a Retry: {answered:?}"
    );
    // A fresh Join (new nonce) for the same id is a new session (session-9.2).
    let s2 = sock();
    let mut l2 = link(2);
    let c2 = common::cookie_for(&s2, addr, 9);
    s2.send_to(&sealed_join(&l2, 9, SlotRequest::One, &c2), addr)
        .unwrap();
    assert!(recv_auth(&s2, &mut l2, 20, welcome).iter().any(welcome));
    let err = stop_server(&mut srv);
    assert!(!err.contains("auth: replayed join"), "{err}");
    // Session 9 ended once (the first); the fresh Join's session-9.2 was still open.
    assert!(
        err.contains("sessions [(9, \"Timeout: session never started"),
        "{err}"
    );
    assert!(out.join("session-9.2").exists());
    assert!(!out.join("session-9.3").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn sigterm_sends_every_user_an_authenticated_shutdown() {
    let out = tmp("auth-sigterm");
    let (mut srv, addr) = server(&out, &["--mode", "lockstep"]);
    let (s1, s2) = (sock(), sock());
    let (mut l1, mut l2) = (link(3), link(4));
    let c1 = common::cookie_for(&s1, addr, 4);
    s1.send_to(&sealed_join(&l1, 4, SlotRequest::One, &c1), addr)
        .unwrap();
    assert!(recv_auth(&s1, &mut l1, 20, welcome).iter().any(welcome));
    let c2 = common::cookie_for(&s2, addr, 4);
    s2.send_to(&sealed_join(&l2, 4, SlotRequest::Two, &c2), addr)
        .unwrap();
    assert!(recv_auth(&s2, &mut l2, 20, welcome).iter().any(welcome));
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(srv.0.id() as i32, libc::SIGTERM) };
    for (s, l) in [(&s1, &mut l1), (&s2, &mut l2)] {
        let got = recv_auth(s, l, 20, leave(LeaveReason::Shutdown));
        assert!(
            got.iter().any(leave(LeaveReason::Shutdown)),
            "no authenticated Shutdown: {got:?}"
        );
    }
    let err = stop_server(&mut srv);
    assert!(!err.contains("no keys to seal"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}
