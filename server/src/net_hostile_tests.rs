//! The server's state between datagrams under hostile input, sans-IO: a lockstep
//! session of two users runs while valid, mutated, truncated and misdirected
//! datagrams (every kind, from the users' addresses and a stranger's) and timer ticks
//! arrive, with and without a secret. Asserted after every step: nothing panics, the
//! session and ended-session tables stay within their bounds, every queued packet
//! encodes and goes to an address bound to a slot of its session, and every
//! unsolicited answer (Retry, Reject, a Leave answering a Join) goes only to the
//! sender of the datagram that drew it (the server reflects nothing to a third party).

use super::test_options::{addr, options};
use super::{Server, ServerOptions};
use crate::ended::RECENTLY_ENDED;
use protocol::auth::{Nonce, Secret, SessionKeys};
use protocol::cookie::{join_token, Cookie};
use protocol::{
    encode_into, Header, Join, Leave, LeaveReason, Message, Packet, Sender, Slot, SlotRequest,
    SoftwareVersion, Uplink,
};
use std::net::SocketAddr;

const SECRET: &[u8] = b"hostile input secret";
const MAX_SESSIONS: usize = 4;

/// xorshift64*: a fixed seed makes every run the same.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

fn encode(p: &Packet, key: Option<&protocol::auth::MacKey>) -> Vec<u8> {
    let mut b = vec![0u8; protocol::MAX_PACKET_LEN + 64];
    let mut n = encode_into(p, &mut b).unwrap();
    if let Some(k) = key {
        n = protocol::auth::seal(k, &mut b, n).unwrap();
    }
    b.truncate(n);
    b
}

fn header(sender: Sender, sid: u64, tick: u64, seq: u64, hash: u64) -> Header {
    Header {
        sender,
        session_id: sid,
        tick,
        seq,
        config_hash: hash,
    }
}

/// One user as the test plays it.
struct User {
    addr: SocketAddr,
    nonce: Nonce,
    cookie: Option<Cookie>,
    keys: Option<SessionKeys>,
    seq: u64,
}

/// Checks the invariants of the module docs on what `srv` queued in answer to a
/// datagram from `from` (or to a timer tick, `from = None`), then clears the queues
/// as the shell does after sending.
fn check_and_flush(srv: &mut Server, from: Option<SocketAddr>) {
    assert!(srv.sessions.len() <= MAX_SESSIONS, "{}", srv.sessions.len());
    assert!(srv.ended.len() <= RECENTLY_ENDED);
    let mut buf = vec![0u8; protocol::MAX_PACKET_LEN];
    for o in srv.out.drain(..) {
        encode_into(&o.packet, &mut buf).expect("a queued packet does not encode");
        if matches!(o.packet.message, Message::Reject(_)) {
            // An unauthenticated Reject: only ever to the Join it answers.
            assert_eq!(Some(o.to), from, "a Reject reflected to a third party");
            continue;
        }
        let l = srv
            .sessions
            .get(&o.packet.header.session_id)
            .expect("a packet for a session the server does not have");
        assert!(
            [Slot::One, Slot::Two]
                .iter()
                .any(|&s| l.session.peer(s) == Some(o.to)),
            "a packet to {} that holds no slot of session {}: {:?}, peers {:?}",
            o.to,
            o.packet.header.session_id,
            o.packet,
            [l.session.peer(Slot::One), l.session.peer(Slot::Two)]
        );
    }
    for (to, _) in srv.raw.drain(..) {
        assert_eq!(Some(to), from, "an answer reflected to a third party");
    }
}

/// Joins `u` to session 1 (cookie round trip first), asking for `slot`.
fn join_bytes(u: &User, slot: SlotRequest, secret: bool, sid: u64) -> Vec<u8> {
    let p = Packet::new(
        header(Sender::User1, sid, 0, 0, 0),
        Message::Join(Join {
            requested_slot: slot,
            token: join_token(secret.then_some(&u.nonce), u.cookie.as_ref()),
            client_version: SoftwareVersion::CURRENT,
            device: protocol::DeviceCaps::phantom(),
        }),
    );
    let hs = Secret::new(SECRET.to_vec()).unwrap().handshake_key();
    encode(&p, secret.then_some(&hs))
}

fn run(secret: bool, seed: u64, steps: u64) {
    let out = std::env::temp_dir().join(format!(
        "hapticnet-hostile-{}-{secret}-{seed}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&out);
    let mut srv = Server::new(ServerOptions {
        peer_timeout_ms: 200,
        max_sessions: MAX_SESSIONS,
        join_timeout_ms: 150,
        ..options(&out, secret.then_some(SECRET), 400)
    })
    .unwrap();
    let hash = protocol::config_hash(&srv.opts.config);
    let mut users: Vec<User> = (0..3u16)
        .map(|k| User {
            addr: addr(6000 + k),
            nonce: [k as u8 + 1; 16],
            cookie: None,
            keys: None,
            seq: 2,
        })
        .collect();
    let mut now = 0u64;
    // Cookies for all three addresses (the third is the stranger).
    for u in users.iter_mut() {
        let b = join_bytes(u, SlotRequest::Any, secret, 1);
        srv.datagram(&b, u.addr, now);
        let (to, retry) = srv.raw.pop().expect("no Retry");
        assert_eq!(to, u.addr);
        match protocol::decode(&retry).unwrap().message {
            Message::Retry(r) => u.cookie = Some(r.cookie),
            m => panic!("{m:?}"),
        }
        check_and_flush(&mut srv, Some(u.addr));
    }
    let mut rng = Rng(seed);
    let mut tick = [0u64; 2];
    let mut max_tick = 0u64;
    for step in 0..steps {
        now += 1;
        if step % 50 == 49 {
            srv.on_timer(now);
            check_and_flush(&mut srv, None);
            srv.retire(true, now);
            continue;
        }
        // Keep (or get) users 1 and 2 in session 1, and learn their keys.
        let live = srv.sessions.get(&1);
        for (i, slot) in [Slot::One, Slot::Two].into_iter().enumerate() {
            let bound = live.and_then(|l| l.session.peer(slot)) == Some(users[i].addr);
            tick[i] = live.map_or(0, |l| l.session.next_tick());
            max_tick = max_tick.max(tick[i]);
            if !bound {
                // Not (or no longer) in session 1: the next Join is a new client's, with
                // a new nonce (a spent one is never welcomed again).
                users[i].keys = None;
                users[i].seq = 2;
                users[i].nonce = [rng.next() as u8; 16];
            } else if secret && users[i].keys.is_none() {
                let l = live.unwrap();
                let ns = l.auth[slot.index()].as_ref().unwrap().nonce_s;
                users[i].keys = Some(Secret::new(SECRET.to_vec()).unwrap().session_keys(
                    &users[i].nonce,
                    &ns,
                    1,
                    slot,
                ));
            }
        }
        let who = rng.below(3) as usize;
        let u = &users[who];
        // Mostly the sender code of the user's own slot; sometimes the other one.
        let sender = [Sender::User1, Sender::User2][(who + (rng.below(4) == 0) as usize) % 2];
        let up_key = u.keys.as_ref().map(|k| &k.up);
        let sealed = |p: &Packet| encode(p, if secret { up_key } else { None });
        let slot_of = |w: usize| [SlotRequest::One, SlotRequest::Two][w.min(1)];
        let mut bytes = match rng.below(64) {
            0..=7 => join_bytes(
                u,
                slot_of(who),
                secret,
                [0, 1, 2, 3, 5][rng.below(5) as usize],
            ),
            8..=39 => {
                // The next VE tick, one just run (a retransmission) or one ahead.
                let t = (tick[who.min(1)] + rng.below(3)).saturating_sub(1);
                let p = Packet::new(
                    header(sender, 1, t, u.seq, hash),
                    Message::Uplink(Uplink {
                        x: [rng.below(100) as f64 * 1e-4, 0.0, 0.0],
                        y: [rng.below(100) as f64 * 1e-3, 0.0, 0.0],
                        ..Uplink::default()
                    }),
                );
                sealed(&p)
            }
            40 => {
                let reason = [LeaveReason::Done, LeaveReason::Quit, LeaveReason::Error]
                    [rng.below(3) as usize];
                let p = Packet::new(
                    header(sender, 1, tick[who.min(1)], u.seq, hash),
                    Message::Leave(Leave {
                        reason,
                        text: "bye".into(),
                    }),
                );
                sealed(&p)
            }
            41..=44 => sealed(&Packet::new(
                header(sender, 1, 0, u.seq, hash),
                Message::Heartbeat,
            )),
            // A server's packet from a user: never taken.
            45..=48 => sealed(&Packet::new(
                header(Sender::Server, 1, 0, u.seq, hash),
                Message::Reject(protocol::Reject {
                    reason: protocol::RejectReason::Malformed,
                    text: String::new(),
                }),
            )),
            _ => (0..rng.below(200)).map(|_| rng.next() as u8).collect(),
        };
        // Mutate a third of them: flip bytes, cut or extend.
        if rng.below(3) == 0 && !bytes.is_empty() {
            for _ in 0..=rng.below(3) {
                let i = rng.below(bytes.len() as u64) as usize;
                bytes[i] ^= 1 << rng.below(8);
            }
            match rng.below(4) {
                0 => bytes.truncate(rng.below(bytes.len() as u64) as usize),
                1 => bytes.push(rng.next() as u8),
                _ => {}
            }
        }
        let from = u.addr;
        users[who].seq += 1;
        srv.datagram(&bytes, from, now);
        check_and_flush(&mut srv, Some(from));
        srv.retire(false, now);
    }
    assert_eq!(srv.stats.received, steps - steps / 50 + 3);
    // Not vacuous: the users joined and VE ticks ran between the hostile datagrams.
    assert!(max_tick > 0, "{:?}", srv.stats);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn hostile_datagrams_without_a_secret_break_no_invariant() {
    for seed in [1, 2] {
        run(false, seed, 20_000);
    }
}

#[test]
fn hostile_datagrams_with_a_secret_break_no_invariant() {
    for seed in [4, 5] {
        run(true, seed, 20_000);
    }
}
