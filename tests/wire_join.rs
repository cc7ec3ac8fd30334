//! docs/wire.md's Join rules, against the real server over plain UDP: a Join comes
//! from sender 1 or 2 (never 0), carries config hash 0 or the server's, and a refused
//! Join is counted once, under the name of its cause. Before this, a Join from sender
//! 0 took a slot, a Join expecting another config was welcomed, and an unauthenticated
//! Join was counted as both "auth: bad join" and "reject: unauthorized".
//! No timing assertions: deadlines are hang guards.
mod common;
use common::{listening_addr, spawn_server, stop_server, tmp, Proc};

use protocol::{
    decode, encode_into, Header, Join, Message, Packet, RejectReason, Sender, SlotRequest,
    SoftwareVersion,
};
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

fn join(sender: Sender, sid: u64, slot: SlotRequest, config_hash: u64) -> Vec<u8> {
    let p = Packet::new(
        Header {
            sender,
            session_id: sid,
            tick: 0,
            seq: 0,
            config_hash,
        },
        Message::Join(Join {
            requested_slot: slot,
            token: vec![],
            client_version: SoftwareVersion::CURRENT,
            device: protocol::DeviceCaps::phantom(),
        }),
    );
    let mut b = vec![0u8; protocol::MAX_PACKET_LEN];
    let n = encode_into(&p, &mut b).unwrap();
    b.truncate(n);
    b
}

/// Sends `bytes` from a fresh socket and returns the first Welcome or Reject (20 s
/// hang guard). A Retry (address verification, docs/wire.md) is answered as a
/// client does: the same Join again with the cookie appended to its token.
fn answer(addr: SocketAddr, bytes: &[u8]) -> Packet {
    let orig = bytes;
    let mut bytes = bytes.to_vec();
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let limit = Instant::now() + Duration::from_secs(20);
    let mut buf = [0u8; 2048];
    while Instant::now() < limit {
        s.send_to(&bytes, addr).unwrap();
        if let Ok(n) = s.recv(&mut buf) {
            if let Ok(p) = decode(&buf[..n]) {
                match p.message {
                    Message::Welcome(_) | Message::Reject(_) => return p,
                    Message::Retry(r) => bytes = with_cookie(orig, &r.cookie),
                    _ => {}
                }
            }
        }
    }
    panic!("no answer to the Join");
}

/// The server under test; HNET_SERVER_BIN runs another build (e.g. the old one, to
/// see these tests fail against it) with the same test.
fn spawn(out: &std::path::Path, args: &[&str]) -> (Proc, SocketAddr) {
    match std::env::var("HNET_SERVER_BIN") {
        Ok(b) => {
            let mut c = Proc(
                std::process::Command::new(b)
                    .args(["server", "--listen", "127.0.0.1:0", "--out"])
                    .arg(out)
                    .args(args)
                    .stdout(std::process::Stdio::piped())
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap(),
            );
            let a = listening_addr(&mut c.0);
            (c, a)
        }
        Err(_) => spawn_server(out, args),
    }
}

/// The Join in `bytes` with `cookie` appended to its token.
fn with_cookie(bytes: &[u8], cookie: &[u8]) -> Vec<u8> {
    let mut p = decode(bytes).unwrap();
    if let Message::Join(j) = &mut p.message {
        j.token.extend_from_slice(cookie);
    }
    let mut b = vec![0u8; protocol::MAX_PACKET_LEN];
    let n = encode_into(&p, &mut b).unwrap();
    b.truncate(n);
    b
}

fn reject_reason(p: &Packet) -> Option<RejectReason> {
    match &p.message {
        Message::Reject(r) => Some(r.reason),
        _ => None,
    }
}

#[test]
fn a_join_from_sender_0_or_for_another_config_is_refused() {
    let out = tmp("wire-join");
    let (mut server, addr) = spawn(&out, &[]);
    // The accepted case: user 1, hash 0 ("not known yet").
    let w = answer(addr, &join(Sender::User1, 7, SlotRequest::Any, 0));
    assert!(matches!(w.message, Message::Welcome(_)), "{w:?}");
    let hash = w.header.config_hash;
    assert_ne!(hash, 0);
    // Another config's hash: ConfigMismatch, slot 2 stays free ...
    let r = answer(addr, &join(Sender::User2, 7, SlotRequest::Two, hash ^ 1));
    assert_eq!(
        reject_reason(&r),
        Some(RejectReason::ConfigMismatch),
        "{r:?}"
    );
    // ... and the right hash takes it, from a user that says it is user 2.
    let w2 = answer(addr, &join(Sender::User2, 7, SlotRequest::Two, hash));
    assert!(
        matches!(&w2.message, Message::Welcome(w) if w.slot == protocol::Slot::Two),
        "{w2:?}"
    );
    // Sender 0 is the server: Malformed, and no session is created for it.
    let r = answer(addr, &join(Sender::Server, 8, SlotRequest::Any, 0));
    assert_eq!(reject_reason(&r), Some(RejectReason::Malformed), "{r:?}");
    let err = stop_server(&mut server);
    assert!(
        !out.join("session-8").exists(),
        "a refused Join created session 8"
    );
    let line = err
        .lines()
        .find(|l| l.starts_with("server: "))
        .unwrap_or_else(|| panic!("no exit line: {err}"));
    assert!(line.contains("\"reject: config mismatch\""), "{line}");
    assert!(line.contains("\"reject: malformed\""), "{line}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_untagged_join_to_an_authenticated_server_is_counted_once() {
    let out = tmp("wire-join-auth");
    let (mut server, addr) = spawn(&out, &["--secret", "correct horse battery staple"]);
    let r = answer(addr, &join(Sender::User1, 3, SlotRequest::Any, 0));
    assert_eq!(reject_reason(&r), Some(RejectReason::Unauthorized), "{r:?}");
    let err = stop_server(&mut server);
    let line = err
        .lines()
        .find(|l| l.starts_with("server: "))
        .unwrap_or_else(|| panic!("no exit line: {err}"));
    // Counted under its cause, once: the answers to repeated sends of the same Join
    // are each one refusal, so compare the two names' presence, not a count.
    assert!(line.contains("\"auth: bad join\""), "{line}");
    assert!(!line.contains("reject: unauthorized"), "{line}");
    let _ = std::fs::remove_dir_all(&out);
}
