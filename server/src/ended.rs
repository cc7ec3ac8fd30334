//! Sessions that ended, as the server still remembers them (sans-IO: every call takes
//! `now_ms`).
//!
//! **A Join of an ended session is answered, not obeyed.** A client sends its Join
//! every 10 ms until it holds Welcome and Start, so Joins it sent just before the
//! server's Leave reached it are still in flight when the session ends (its join
//! timeout, a peer timeout, a user's Quit). Such a Join must not open a second
//! session under the same id, which nobody waits in and which expires on its own.
//! The rule (TCP's TIME-WAIT state, RFC 9293, applied to this handshake): for
//! [`JOIN_LINGER_MS`] after a session ended, a Join for that session id from the
//! address a slot was bound to, carrying the same [`JoinIdentity`] as the Join that
//! slot was welcomed with, is a retransmission of that Join:
//!
//! * it is answered with the Leave the session sent that slot when it ended, again
//!   (idempotent: a fresh `seq`, same reason, text and tick), so a client whose Leave
//!   was lost learns the end from the next Join it sends;
//! * when the session sent that slot no Leave (the user left or finished by itself),
//!   it is absorbed without an answer (counted as after its session ended);
//! * it never creates a session, keys or a recording;
//! * the answers come out of the budget of unverified Rejects (20 per 50 ms, in
//!   `crate::net`), with or without a secret: the same bytes may be a captured Join
//!   replayed from the client's address.
//!
//! (A client that never received any Welcome ignores such a Leave, since it was never
//! in the session; it is welcomed into a new one after the window.)
//!
//! A Join that is not a retransmission still opens a session: a new client nonce
//! (authenticated), other contents or another address (unauthenticated), or any Join
//! after the window. Without a secret, a client restarted on the same address with
//! the same Join inside the window is indistinguishable from a retransmission and is
//! told the old session ended; it joins on its next try after the window (the
//! hapticnet client binds an ephemeral port, so a restarted one has another address).
//! With a secret, a Join with a spent nonce after the window is still dropped
//! without an answer (the spent list in `crate::net`).
//!
//! Memory is bounded: the newest [`RECENTLY_ENDED`] sessions, each with at most two
//! slots (address, identity, one Leave of at most 308 bytes and the slot's keys).

use crate::auth_gate::SlotAuth;
use protocol::auth::Nonce;
use protocol::{Header, Join, Packet};
use std::collections::VecDeque;
use std::net::SocketAddr;

/// How long after a session ended (ms) a Join can still be a retransmission of one of
/// its Joins. A client stops sending Joins when the Leave reaches it, so its last Join
/// arrives about one round trip after the end. 5 s is more than twice the round trip
/// of the longest path `hapticnet run` accepts on the default 1 ms period (it refuses
/// a netem delay beyond 1000 ticks, 1 s, each way; the tests use at most 20 ms), and
/// short enough that a client restarted on the same address (unauthenticated mode,
/// see the module docs) waits only seconds. On a path with a round trip beyond 5 s a
/// Join could still cross the end and open a second session, which then expires by
/// its own join timeout. TCP keeps its TIME-WAIT for 2 MSL (RFC 9293: MSL 2 min;
/// Linux waits 60 s in all), sized for segments the network may hold for minutes;
/// here a few round trips cover the Joins in flight.
pub const JOIN_LINGER_MS: u64 = 5_000;

/// How many ended sessions the server remembers (for the rule above, and to count a
/// late datagram of one as "after their session ended" rather than unknown).
pub const RECENTLY_ENDED: usize = 64;

/// What makes a Join the same Join across its retransmissions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JoinIdentity {
    /// With a secret: the client nonce (16 random bytes a client draws once and
    /// repeats in every retransmission; authenticated by the Join's tag).
    Nonce(Nonce),
    /// Without a secret: the Join's header and body apart from the address cookie
    /// (which changes with the cookie's time bucket) and the seq (always 0).
    Contents(JoinContents),
}

/// The fields of an unauthenticated Join that its retransmissions repeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JoinContents {
    sender: u8,
    config_hash: u64,
    requested_slot: protocol::SlotRequest,
    client_version: protocol::SoftwareVersion,
    /// The device numbers as IEEE-754 bits (exact comparison; all are finite).
    device_bits: [u64; 4],
}

impl JoinIdentity {
    /// The identity of a Join with `header`, `join` and (with a secret, verified)
    /// client nonce `nonce_c`.
    pub fn of(header: &Header, join: &Join, nonce_c: Option<Nonce>) -> JoinIdentity {
        if let Some(n) = nonce_c {
            return JoinIdentity::Nonce(n);
        }
        let d = &join.device;
        JoinIdentity::Contents(JoinContents {
            sender: header.sender.code(),
            config_hash: header.config_hash,
            requested_slot: join.requested_slot,
            client_version: join.client_version,
            device_bits: [
                d.max_force_n.to_bits(),
                d.max_stiffness_n_per_m.to_bits(),
                d.max_damping_n_s_per_m.to_bits(),
                d.nominal_rate_hz.to_bits(),
            ],
        })
    }
}

/// One slot of an ended session.
#[derive(Debug, Clone)]
pub struct EndedSlot {
    /// The address the slot was bound to when the session ended.
    pub addr: SocketAddr,
    /// The identity of the Join the slot was last welcomed with.
    pub join: JoinIdentity,
    /// The Leave the session sent the slot when it ended (`None`: none).
    pub leave: Option<Packet>,
    /// The slot's keys (authenticated mode), to seal that Leave again.
    pub auth: Option<SlotAuth>,
}

/// One ended session.
#[derive(Debug, Clone)]
pub struct EndedSession {
    /// Session id.
    pub id: u64,
    /// When it ended (server ms).
    pub ended_ms: u64,
    /// The `seq` of the last packet it sent; answers continue from there.
    pub seq: u64,
    /// Its two slots (`None`: nobody held it).
    pub slots: [Option<EndedSlot>; 2],
}

/// What to do with a Join that is a retransmission of an ended session's Join.
#[derive(Debug)]
pub enum Retransmitted<'a> {
    /// Send this Leave (its `seq` already fresh), sealed with `auth` when present.
    Answer {
        /// The Leave, as the session sent it but for the header's `seq` (boxed: a
        /// packet can be a Welcome's size).
        leave: Box<Packet>,
        /// The slot's keys (authenticated mode).
        auth: Option<&'a SlotAuth>,
    },
    /// The session sent this slot no Leave: drop the Join without an answer.
    Absorb,
}

/// The newest [`RECENTLY_ENDED`] ended sessions.
#[derive(Debug, Default)]
pub struct EndedSessions {
    entries: VecDeque<EndedSession>,
}

impl EndedSessions {
    /// Remembers a session that ended (the oldest is forgotten beyond the bound).
    pub fn push(&mut self, s: EndedSession) {
        if self.entries.len() == RECENTLY_ENDED {
            self.entries.pop_front();
        }
        self.entries.push_back(s);
    }

    /// True when a session with id `sid` is among the remembered ones.
    pub fn contains(&self, sid: u64) -> bool {
        self.entries.iter().any(|e| e.id == sid)
    }

    /// How many sessions are remembered (at most [`RECENTLY_ENDED`]).
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when none is.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Decides whether a Join for session `sid` from `from` with identity `id`,
    /// arriving at `now_ms`, is a retransmission of the Join of a slot of an ended
    /// session (module docs): `None` when it is not (a new Join). The newest ended
    /// session with that id that matches decides.
    pub fn retransmission(
        &mut self,
        sid: u64,
        from: SocketAddr,
        id: &JoinIdentity,
        now_ms: u64,
    ) -> Option<Retransmitted<'_>> {
        let e = self.entries.iter_mut().rev().find(|e| {
            e.id == sid
                && now_ms.saturating_sub(e.ended_ms) <= JOIN_LINGER_MS
                && e.slots
                    .iter()
                    .flatten()
                    .any(|s| s.addr == from && s.join == *id)
        })?;
        let slot = e
            .slots
            .iter()
            .flatten()
            .find(|s| s.addr == from && s.join == *id)?;
        let Some(leave) = &slot.leave else {
            return Some(Retransmitted::Absorb);
        };
        e.seq += 1;
        let mut leave = Box::new(leave.clone());
        leave.header.seq = e.seq;
        Some(Retransmitted::Answer {
            leave,
            auth: slot.auth.as_ref(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{DeviceCaps, Leave, LeaveReason, Message, Sender, SlotRequest};

    fn addr(p: u16) -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], p))
    }

    fn join(slot: SlotRequest) -> (Header, Join) {
        let h = Header {
            sender: Sender::User1,
            session_id: 3,
            tick: 0,
            seq: 0,
            config_hash: 0,
        };
        let j = Join {
            requested_slot: slot,
            token: vec![1; 12],
            client_version: protocol::SoftwareVersion::CURRENT,
            device: DeviceCaps::phantom(),
        };
        (h, j)
    }

    fn leave_packet(seq: u64) -> Packet {
        Packet::new(
            Header {
                sender: Sender::Server,
                session_id: 3,
                tick: 0,
                seq,
                config_hash: 9,
            },
            Message::Leave(Leave {
                reason: LeaveReason::Timeout,
                text: "never started".into(),
            }),
        )
    }

    fn ended(join: JoinIdentity, leave: Option<Packet>) -> EndedSession {
        EndedSession {
            id: 3,
            ended_ms: 1_000,
            seq: 4,
            slots: [
                Some(EndedSlot {
                    addr: addr(5000),
                    join,
                    leave,
                    auth: None,
                }),
                None,
            ],
        }
    }

    #[test]
    fn only_the_same_join_from_the_same_address_in_the_window_is_a_retransmission() {
        let (h, j) = join(SlotRequest::One);
        let id = JoinIdentity::of(&h, &j, None);
        let mut t = EndedSessions::default();
        t.push(ended(id, Some(leave_packet(4))));
        // The same Join again: the Leave again, each time with a fresh seq.
        for want_seq in [5, 6] {
            match t.retransmission(3, addr(5000), &id, 1_200) {
                Some(Retransmitted::Answer { leave, auth: None }) => {
                    assert_eq!(leave.header.seq, want_seq);
                    assert_eq!(leave.message, leave_packet(0).message);
                }
                r => panic!("not answered with the Leave: {r:?}"),
            }
        }
        // A cookie from another time bucket is the same Join.
        let mut j2 = j.clone();
        j2.token = vec![2; 12];
        let same = JoinIdentity::of(&h, &j2, None);
        assert!(t.retransmission(3, addr(5000), &same, 1_200).is_some());
        // Negatives: each of these is a new Join.
        let other_slot = JoinIdentity::of(&h, &join(SlotRequest::Two).1, None);
        assert!(t
            .retransmission(3, addr(5000), &other_slot, 1_200)
            .is_none());
        assert!(t.retransmission(3, addr(5001), &id, 1_200).is_none());
        assert!(t.retransmission(4, addr(5000), &id, 1_200).is_none());
        assert!(t
            .retransmission(3, addr(5000), &id, 1_000 + JOIN_LINGER_MS + 1)
            .is_none());
        assert!(t
            .retransmission(3, addr(5000), &id, 1_000 + JOIN_LINGER_MS)
            .is_some());
    }

    #[test]
    fn with_a_secret_the_nonce_decides_and_a_slot_without_a_leave_absorbs() {
        let (h, j) = join(SlotRequest::Any);
        let mut t = EndedSessions::default();
        t.push(ended(JoinIdentity::Nonce([7; 16]), None));
        let same = JoinIdentity::of(&h, &j, Some([7; 16]));
        assert!(matches!(
            t.retransmission(3, addr(5000), &same, 1_001),
            Some(Retransmitted::Absorb)
        ));
        let fresh = JoinIdentity::of(&h, &j, Some([8; 16]));
        assert!(t.retransmission(3, addr(5000), &fresh, 1_001).is_none());
        // An unauthenticated Join never matches an authenticated slot.
        let plain = JoinIdentity::of(&h, &j, None);
        assert!(t.retransmission(3, addr(5000), &plain, 1_001).is_none());
    }

    #[test]
    fn the_table_keeps_the_newest_sessions_only() {
        let id = JoinIdentity::Nonce([1; 16]);
        let mut t = EndedSessions::default();
        for k in 0..RECENTLY_ENDED as u64 + 1 {
            let mut e = ended(id, None);
            e.id = 100 + k;
            t.push(e);
        }
        assert_eq!(t.len(), RECENTLY_ENDED);
        assert!(!t.contains(100), "the oldest is forgotten");
        assert!(t.contains(101) && t.contains(100 + RECENTLY_ENDED as u64));
    }
}
