//! Issue #13, "Tick claims": until a client's address is verified (a cookie round
//! trip, `docs/wire.md` "Address verification"), no reply is larger than the request
//! that caused it, and a Join with a wrong or another address's cookie gets nothing
//! but a Retry (no session, no Welcome, no Reject). Spawns the real server and speaks
//! the wire protocol from plain UDP sockets. Waits are hang guards; what is asserted
//! is what came back, in bytes.
//!
//! `HNET_SERVER_BIN=path` runs the same requests against another build (e.g. the one
//! before the cookie, where this test fails: a Welcome was 4.8x its Join) and prints
//! its amplification factor.
mod common;
use common::{cookie_for, tmp};

use client::auth_link::AuthLink;
use protocol::auth::Secret;
use protocol::*;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

const SECRET: &str = "cookie-test-secret";

fn spawn(out: &std::path::Path, args: &[&str]) -> (common::Proc, SocketAddr) {
    match std::env::var("HNET_SERVER_BIN") {
        Ok(b) => {
            let mut c = common::Proc(
                std::process::Command::new(b)
                    .args(["server", "--listen", "127.0.0.1:0", "--out"])
                    .arg(out)
                    .args(args)
                    .stdout(std::process::Stdio::piped())
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap(),
            );
            let a = common::listening_addr(&mut c.0);
            (c, a)
        }
        Err(_) => common::spawn_server(out, args),
    }
}

fn sock() -> UdpSocket {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    s
}

fn join(sid: u64, token: Vec<u8>, major: u16) -> Packet {
    Packet::new(
        Header {
            sender: Sender::User1,
            session_id: sid,
            tick: 0,
            seq: 0,
            config_hash: 0,
        },
        Message::Join(Join {
            requested_slot: SlotRequest::One,
            token,
            client_version: SoftwareVersion {
                major,
                ..SoftwareVersion::CURRENT
            },
            device: protocol::DeviceCaps::phantom(),
        }),
    )
}

/// `p` encoded and, with `l`, sealed with the handshake key.
fn bytes(p: &Packet, l: Option<&AuthLink>) -> Vec<u8> {
    let mut b = vec![0u8; MAX_PACKET_LEN + 64];
    let n = encode_into(p, &mut b).unwrap();
    let n = l.map_or(n, |l| l.seal_join(&mut b, n).unwrap());
    b.truncate(n);
    b
}

/// Sends `req` from `s` and collects every reply (bytes): waits up to 20 s for the
/// first one when `answered`, then 300 ms for more.
fn exchange(s: &UdpSocket, to: SocketAddr, req: &[u8], answered: bool) -> Vec<Vec<u8>> {
    s.send_to(req, to).unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 2048];
    let first = Duration::from_secs(if answered { 20 } else { 0 }) + Duration::from_millis(300);
    let start = Instant::now();
    let mut last: Option<Instant> = None;
    loop {
        let done = match last {
            Some(t) => t.elapsed() >= Duration::from_millis(300),
            None => start.elapsed() >= first,
        };
        if done {
            return got;
        }
        if let Ok(n) = s.recv(&mut buf) {
            got.push(buf[..n].to_vec());
            last = Some(Instant::now());
        }
    }
}

fn kind(d: &[u8]) -> Option<MessageKind> {
    decode_header(d).ok().map(|(_, k)| k)
}

/// Totals over the unverified requests: (request bytes, reply bytes).
#[derive(Default)]
struct Tally {
    sent: usize,
    back: usize,
}

impl Tally {
    /// Sends one unverified request and checks that no reply outgrows it and every
    /// reply is a Retry.
    fn unverified(
        &mut self,
        what: &str,
        s: &UdpSocket,
        to: SocketAddr,
        req: &[u8],
        answered: bool,
    ) {
        let replies = exchange(s, to, req, answered);
        let back: usize = replies.iter().map(Vec::len).sum();
        println!(
            "{what}: {} B -> {back} B in {} replies {:?}",
            req.len(),
            replies.len(),
            replies.iter().map(|r| kind(r)).collect::<Vec<_>>()
        );
        self.sent += req.len();
        self.back += back;
        assert!(
            back <= req.len(),
            "{what}: {back} B answered to an unverified {} B request",
            req.len()
        );
        for r in &replies {
            assert_eq!(kind(r), Some(MessageKind::Retry), "{what}: not a Retry");
        }
        if answered {
            assert!(!replies.is_empty(), "{what}: no Retry at all");
        }
    }

    fn report(&self, mode: &str) {
        println!(
            "{mode}: unverified requests {} B, replies {} B, amplification {:.3}",
            self.sent,
            self.back,
            self.back as f64 / self.sent as f64
        );
    }
}

#[test]
fn without_a_secret_nothing_unverified_is_answered_with_more_than_a_small_retry() {
    let out = tmp("cookie-plain");
    let (mut server, addr) = spawn(&out, &[]);
    let mut t = Tally::default();
    let (s, other) = (sock(), sock());
    let plain = bytes(&join(77, vec![], 0), None);
    t.unverified("join, no cookie", &s, addr, &plain, true);
    let wrong = bytes(&join(77, vec![0x5a; COOKIE_LEN], 0), None);
    t.unverified("join, wrong cookie", &s, addr, &wrong, true);
    let theirs = cookie_for(&other, addr, 77);
    let stolen = bytes(&join(77, theirs.to_vec(), 0), None);
    t.unverified("join, another address's cookie", &s, addr, &stolen, true);
    let bad_version = bytes(&join(77, vec![], 99), None);
    t.unverified("join, bad version, no cookie", &s, addr, &bad_version, true);
    let odd = bytes(&join(77, vec![1, 2, 3, 4, 5], 0), None);
    t.unverified("join, 5-byte token", &s, addr, &odd, true);
    let hb = Packet::new(
        Header {
            sender: Sender::User1,
            session_id: 77,
            tick: 0,
            seq: 1,
            config_hash: 0,
        },
        Message::Heartbeat,
    );
    t.unverified("heartbeat", &s, addr, &encode(&hb).unwrap(), false);
    t.unverified("garbage", &s, addr, b"HNET\x01\x00\x01\x01", false);
    t.report("no secret");
    assert!(
        !out.join("session-77").exists(),
        "an unverified Join created a session"
    );
    // The Join with its own cookie is verified: Welcome.
    let mine = cookie_for(&s, addr, 77);
    let good = bytes(&join(77, mine.to_vec(), 0), None);
    let replies = exchange(&s, addr, &good, true);
    let welcome = replies
        .iter()
        .find(|r| kind(r) == Some(MessageKind::Welcome))
        .expect("no Welcome for the verified Join");
    println!(
        "verified join: {} B -> Welcome {} B ({:.2}x, allowed: the address is verified)",
        good.len(),
        welcome.len(),
        welcome.len() as f64 / good.len() as f64
    );
    // The other address's cookie still works for its own address only.
    let back = exchange(&other, addr, &stolen, true);
    assert!(back
        .iter()
        .any(|r| kind(r) == Some(MessageKind::Reject) || kind(r) == Some(MessageKind::Welcome)));
    let err = common::stop_server(&mut server);
    assert!(
        err.contains("join: retry sent (address not verified)"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn with_a_secret_the_cookie_comes_before_the_tag_and_binds_the_address() {
    let out = tmp("cookie-auth");
    let (mut server, addr) = spawn(&out, &["--secret", SECRET]);
    let secret = Secret::new(SECRET.as_bytes().to_vec()).unwrap();
    let l = AuthLink::new(secret, [3; 16]);
    let wrong = AuthLink::new(Secret::new(b"a guess".to_vec()).unwrap(), [4; 16]);
    let mut t = Tally::default();
    let (s, other) = (sock(), sock());
    let untagged = bytes(&join(5, vec![], 0), None);
    t.unverified("untagged join, no cookie", &s, addr, &untagged, true);
    let sealed = bytes(&join(5, l.token(None), 0), Some(&l));
    t.unverified("sealed join, no cookie", &s, addr, &sealed, true);
    let bad = bytes(&join(5, l.token(Some(&[0x77; COOKIE_LEN])), 0), Some(&l));
    t.unverified("sealed join, wrong cookie", &s, addr, &bad, true);
    let theirs = cookie_for(&other, addr, 5);
    let stolen = bytes(&join(5, l.token(Some(&theirs)), 0), Some(&l));
    t.unverified(
        "sealed join, another address's cookie",
        &s,
        addr,
        &stolen,
        true,
    );
    t.report("secret");
    assert!(
        !out.join("session-5").exists(),
        "an unverified Join created a session"
    );
    let mine = cookie_for(&s, addr, 5);
    // Verified address, wrong secret: now it may be told so.
    let guess = bytes(&join(5, wrong.token(Some(&mine)), 0), Some(&wrong));
    let back = exchange(&s, addr, &guess, true);
    assert!(
        back.iter().any(|r| kind(r) == Some(MessageKind::Reject)),
        "a verified Join with the wrong secret was not refused"
    );
    assert!(!back.iter().any(|r| kind(r) == Some(MessageKind::Welcome)));
    // Verified address, right secret: Welcome.
    let good = bytes(&join(5, l.token(Some(&mine)), 0), Some(&l));
    let back = exchange(&s, addr, &good, true);
    assert!(
        back.iter().any(|r| kind(r) == Some(MessageKind::Welcome)),
        "the verified, authenticated Join was not welcomed"
    );
    common::stop_server(&mut server);
    let _ = std::fs::remove_dir_all(&out);
}
