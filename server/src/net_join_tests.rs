//! The server's state machine between datagrams, driven sans-IO (every call takes
//! `now`, nothing touches a socket): a Join retransmitted by a client before the
//! server's Leave reached it, arriving after its session expired on the join timeout,
//! is answered with that Leave again and opens no second session; a new Join from the
//! same client still opens one (`crate::ended`).

use super::test_options::{addr, options, JOIN_TIMEOUT_MS};
use super::{Server, REJECT_NOT_SENT, REPLAYED_JOIN};
use crate::ended::JOIN_LINGER_MS;
use protocol::auth::{Nonce, Secret};
use protocol::cookie::{join_token, Cookie};
use protocol::{
    decode, encode_into, Header, Join, LeaveReason, Message, Packet, Sender, SlotRequest,
    SoftwareVersion,
};
use std::net::SocketAddr;

const SECRET: &[u8] = b"join race secret";

/// A scratch recording directory for test `name`.
fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("hapticnet-joinrace-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The datagram of a Join for session 1 asking for `slot`, with the client nonce
/// `nonce` (sealed with the handshake key) or unauthenticated.
fn join(slot: SlotRequest, nonce: Option<Nonce>, cookie: Option<&Cookie>) -> Vec<u8> {
    let p = Packet::new(
        Header {
            sender: Sender::User1,
            session_id: 1,
            tick: 0,
            seq: 0,
            config_hash: 0,
        },
        Message::Join(Join {
            requested_slot: slot,
            token: join_token(nonce.as_ref(), cookie),
            client_version: SoftwareVersion::CURRENT,
            device: protocol::DeviceCaps::phantom(),
        }),
    );
    let mut b = vec![0u8; protocol::MAX_PACKET_LEN + protocol::auth::TAG_LEN];
    let mut n = encode_into(&p, &mut b).unwrap();
    if nonce.is_some() {
        let hs = Secret::new(SECRET.to_vec()).unwrap().handshake_key();
        n = protocol::auth::seal(&hs, &mut b, n).unwrap();
    }
    b.truncate(n);
    b
}

/// Everything the server queued for `to` since the last call, decoded (a sealed
/// datagram without its trailer; its tag is checked where a test needs it), and the
/// raw datagrams.
fn sent_to(srv: &mut Server, to: SocketAddr) -> (Vec<Packet>, Vec<Vec<u8>>) {
    let mut got: Vec<Packet> = srv
        .out
        .drain(..)
        .filter(|o| o.to == to)
        .map(|o| o.packet)
        .collect();
    let mut raw = Vec::new();
    for (a, bytes) in srv.raw.drain(..) {
        if a != to {
            continue;
        }
        let p = decode(&bytes).or_else(|_| {
            let (covered, _) = protocol::auth::split_tag(&bytes).unwrap();
            decode(covered)
        });
        got.push(p.expect("the server queued an undecodable datagram"));
        raw.push(bytes);
    }
    (got, raw)
}

fn is_leave(p: &Packet) -> bool {
    matches!(&p.message, Message::Leave(l) if l.reason == LeaveReason::Timeout)
}

fn is_welcome(p: &Packet) -> bool {
    matches!(p.message, Message::Welcome(_))
}

/// The cookie of the Retry the server answers a cookie-less `join` with.
fn cookie(srv: &mut Server, from: SocketAddr, join_bytes: &[u8], now: u64) -> Cookie {
    srv.datagram(join_bytes, from, now);
    let (got, _) = sent_to(srv, from);
    match got.as_slice() {
        [Packet {
            message: Message::Retry(r),
            ..
        }] => r.cookie,
        g => panic!("no Retry: {g:?}"),
    }
}

/// One datagram in, then what the shell does after it (retire ended sessions).
fn deliver(srv: &mut Server, bytes: &[u8], from: SocketAddr, now: u64) {
    srv.datagram(bytes, from, now);
    srv.retire(false, now);
}

/// Lets the join timeout expire: the timer fires and the shell retires the session.
fn expire(srv: &mut Server, now: u64) {
    srv.on_timer(now);
    srv.retire(true, now);
}

#[test]
fn without_a_secret_a_join_retransmitted_across_the_expiry_gets_the_leave_not_a_session() {
    let out = scratch("plain");
    let mut srv = Server::new(options(&out, None, 100)).unwrap();
    let a = addr(5000);
    let c = cookie(&mut srv, a, &join(SlotRequest::One, None, None), 0);
    let j = join(SlotRequest::One, None, Some(&c));
    deliver(&mut srv, &j, a, 0);
    assert!(sent_to(&mut srv, a).0.iter().any(is_welcome));
    // The partner never comes: the session expires and user 1 is sent Leave Timeout.
    let end = JOIN_TIMEOUT_MS + 1;
    expire(&mut srv, end);
    let (got, _) = sent_to(&mut srv, a);
    let first_leave = got.iter().find(|p| is_leave(p)).expect("no Leave").clone();
    assert!(srv.sessions.is_empty());
    assert_eq!(srv.stats.sessions_ended.len(), 1);
    // A Join the client sent before that Leave reached it: the same datagram, from the
    // same address. It is answered with the Leave again and opens nothing.
    for k in 1..=2u64 {
        deliver(&mut srv, &j, a, end + k);
        let (got, _) = sent_to(&mut srv, a);
        assert!(
            srv.sessions.is_empty(),
            "a retransmitted Join opened session(s) {:?}",
            srv.sessions.keys().collect::<Vec<_>>()
        );
        assert!(!got.iter().any(is_welcome), "welcomed again: {got:?}");
        let [leave] = got.as_slice() else {
            panic!("not answered with exactly one Leave: {got:?}")
        };
        assert_eq!(leave.message, first_leave.message);
        assert_eq!(leave.header.session_id, 1);
        assert_eq!(leave.header.seq, first_leave.header.seq + k, "a fresh seq");
    }
    assert!(!out.join("session-1.2").exists(), "a second recording");
    assert_eq!(srv.stats.join_retransmissions, 2);
    // Negative of the refusal, same client address: another Join (it asks for slot 2
    // now) is new and opens a session.
    deliver(
        &mut srv,
        &join(SlotRequest::Two, None, Some(&c)),
        a,
        end + 3,
    );
    assert!(sent_to(&mut srv, a).0.iter().any(is_welcome));
    assert_eq!(srv.sessions.len(), 1);
    assert!(out.join("session-1.2").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn without_a_secret_the_same_join_after_the_window_opens_a_session() {
    let out = scratch("plain-window");
    let mut srv = Server::new(options(&out, None, 100)).unwrap();
    let a = addr(5001);
    let c = cookie(&mut srv, a, &join(SlotRequest::One, None, None), 0);
    let j = join(SlotRequest::One, None, Some(&c));
    deliver(&mut srv, &j, a, 0);
    let end = JOIN_TIMEOUT_MS + 1;
    expire(&mut srv, end);
    sent_to(&mut srv, a);
    // From another address the same Join is a new one (another client).
    let b = addr(5002);
    let cb = cookie(&mut srv, b, &join(SlotRequest::One, None, None), end + 1);
    deliver(
        &mut srv,
        &join(SlotRequest::One, None, Some(&cb)),
        b,
        end + 1,
    );
    assert!(sent_to(&mut srv, b).0.iter().any(is_welcome));
    assert_eq!(srv.sessions.len(), 1);
    expire(&mut srv, 2 * end + 1);
    sent_to(&mut srv, b);
    assert!(srv.sessions.is_empty());
    // At the window's end it is still a retransmission of the first session's Join.
    deliver(&mut srv, &j, a, end + JOIN_LINGER_MS);
    assert!(srv.sessions.is_empty());
    let (got, _) = sent_to(&mut srv, a);
    assert!(matches!(got.as_slice(), [p] if is_leave(p)), "{got:?}");
    // After the window the same Join from the first address is a new one (the
    // cookie, issued at 0 ms, still verifies: its bucket is 10 s).
    deliver(&mut srv, &j, a, end + JOIN_LINGER_MS + 1);
    assert!(sent_to(&mut srv, a).0.iter().any(is_welcome));
    assert_eq!(srv.sessions.len(), 1);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn with_a_secret_the_same_nonce_gets_the_sealed_leave_and_a_new_nonce_a_session() {
    let out = scratch("auth");
    let mut srv = Server::new(options(&out, Some(SECRET), 100)).unwrap();
    let a = addr(5003);
    let n1: Nonce = [1; 16];
    let c = cookie(&mut srv, a, &join(SlotRequest::One, Some(n1), None), 0);
    let j = join(SlotRequest::One, Some(n1), Some(&c));
    deliver(&mut srv, &j, a, 0);
    assert!(sent_to(&mut srv, a).0.iter().any(is_welcome));
    let ns = srv.sessions[&1].auth[0].as_ref().unwrap().nonce_s;
    let end = JOIN_TIMEOUT_MS + 1;
    expire(&mut srv, end);
    assert!(sent_to(&mut srv, a).0.iter().any(is_leave));
    assert!(srv.sessions.is_empty());
    // The retransmitted Join (same nonce, same address): the Leave again, sealed
    // under the ended slot's server -> client key, so the client can take it.
    deliver(&mut srv, &j, a, end + 1);
    let (got, raw) = sent_to(&mut srv, a);
    assert!(
        srv.sessions.is_empty(),
        "a retransmitted Join opened a session"
    );
    assert!(matches!(got.as_slice(), [p] if is_leave(p)), "{got:?}");
    let keys = Secret::new(SECRET.to_vec())
        .unwrap()
        .session_keys(&n1, &ns, 1, protocol::Slot::One);
    assert!(
        protocol::auth::open(&keys.down, &raw[0]).is_ok(),
        "not sealed with K_down"
    );
    let other =
        Secret::new(SECRET.to_vec())
            .unwrap()
            .session_keys(&n1, &[9; 16], 1, protocol::Slot::One);
    assert!(protocol::auth::open(&other.down, &raw[0]).is_err());
    assert!(!out.join("session-1.2").exists());
    // After the window the spent nonce is still never a session (no answer at all).
    deliver(&mut srv, &j, a, end + JOIN_LINGER_MS + 1);
    assert!(sent_to(&mut srv, a).0.is_empty());
    assert!(srv.sessions.is_empty());
    assert_eq!(srv.stats.rejected.get(REPLAYED_JOIN), Some(&1));
    // Negative: the same client with a new nonce (a new Join) is welcomed at once.
    let n2: Nonce = [2; 16];
    let later = end + JOIN_LINGER_MS + 2;
    deliver(
        &mut srv,
        &join(SlotRequest::One, Some(n2), Some(&c)),
        a,
        later,
    );
    assert!(sent_to(&mut srv, a).0.iter().any(is_welcome));
    assert_eq!(srv.sessions.len(), 1);
    assert!(out.join("session-1.2").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_flood_of_retransmitted_joins_is_answered_within_the_reject_budget_only() {
    let out = scratch("budget");
    let mut srv = Server::new(options(&out, Some(SECRET), 100)).unwrap();
    let a = addr(5004);
    let n: Nonce = [3; 16];
    let c = cookie(&mut srv, a, &join(SlotRequest::One, Some(n), None), 0);
    let j = join(SlotRequest::One, Some(n), Some(&c));
    deliver(&mut srv, &j, a, 0);
    let end = JOIN_TIMEOUT_MS + 1;
    expire(&mut srv, end);
    sent_to(&mut srv, a);
    // 25 copies within one timer period: 20 answers (the budget), 5 counted unsent.
    for _ in 0..25 {
        deliver(&mut srv, &j, a, end + 1);
    }
    let (got, _) = sent_to(&mut srv, a);
    assert_eq!(got.len(), 20, "{got:?}");
    assert!(got.iter().all(is_leave));
    assert_eq!(srv.stats.rejected.get(REJECT_NOT_SENT), Some(&5));
    assert!(srv.sessions.is_empty());
    // The next timer tick refills the budget: a client's next retransmission is
    // answered again.
    srv.on_timer(end + 50);
    deliver(&mut srv, &j, a, end + 50);
    assert!(matches!(sent_to(&mut srv, a).0.as_slice(), [p] if is_leave(p)));
    let _ = std::fs::remove_dir_all(&out);
}
