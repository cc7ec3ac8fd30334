//! The server's side of packet authentication (sans-IO: the shell passes nonces
//! drawn from the OS and the datagram's source address in).
//!
//! Rules (see `docs/wire.md`, "Authentication"):
//! * A Join must carry the client nonce as the first 16 bytes of its token (the
//!   address cookie may follow, `crate::verify`) and a tag under the handshake key;
//!   otherwise it is refused ("auth: bad join").
//! * Every other datagram from a user must verify under its slot's `up` key, with a
//!   `seq` the slot's replay window accepts. The window moves only after the tag
//!   verified.
//! * **NAT rebinding.** A datagram for a slot from a source address other than the
//!   bound one is accepted only when its tag verifies *and* its `seq` is beyond the
//!   window's right edge (newer than anything accepted). Its payload is used (it is
//!   authentic and fresh), but the slot only *rebinds* (the server starts sending
//!   there) after [`REBIND_AFTER`] such datagrams from that same address with no
//!   authentic datagram from the bound address in between. Anything else from a
//!   wrong address is "auth: wrong source address".
//!
//!   Why the count: an attacker who can see the client's packets (off-path packet
//!   forwarding, RFC 9000 §9.3.3) can copy one and win the race to the server; a
//!   rebind on the first fresh packet would then point the downlink at the attacker
//!   until the next real packet moved it back. A real NAT rebinding silences the old
//!   address, so the count fills within a few ticks; a copier's race is undone by the
//!   original arriving from the bound address (even as a duplicate, which still
//!   proves that path alive), so it would have to win [`REBIND_AFTER`] races in a row.

use protocol::auth::{seal, seal_with, MacKey, Nonce, ReplayWindow, Secret, SessionKeys, TAG_LEN};
use protocol::Slot;
use std::net::SocketAddr;

/// Counter name: a Join without a valid handshake tag or nonce (e.g. wrong secret).
pub const BAD_JOIN: &str = "auth: bad join";
/// Counter name: the tag does not verify under the slot's key.
pub const BAD_TAG: &str = "auth: bad tag";
/// Counter name: duplicate or too-old `seq`.
pub const REPLAYED: &str = "auth: replayed";
/// Counter name: from an address other than the slot's, and not a valid rebinding.
pub const WRONG_SOURCE: &str = "auth: wrong source address";
/// Counter name: a user packet for a slot that has no keys (never joined).
pub const NO_KEYS: &str = "auth: slot has no keys";

/// Authentic fresh datagrams from one new address, with the bound address silent in
/// between, that move a slot there (see the module docs).
pub const REBIND_AFTER: u32 = 3;

/// Keys and replay state of one joined slot.
#[derive(Debug, Clone)]
pub struct SlotAuth {
    /// The client's nonce (its Join token).
    pub nonce_c: Nonce,
    /// The server's nonce (sent after the Welcome).
    pub nonce_s: Nonce,
    keys: SessionKeys,
    rx: ReplayWindow,
    /// A new address that sent authentic fresh datagrams, and how many in a row.
    candidate: Option<(SocketAddr, u32)>,
}

/// What [`SlotAuth::admit`] decided for an authentic packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admit {
    /// From the bound address.
    Bound,
    /// From a new address, with a valid tag and a fresh `seq`, but not yet
    /// [`REBIND_AFTER`] of them in a row: use the payload, keep the binding.
    Candidate,
    /// From a new address, the [`REBIND_AFTER`]th authentic fresh datagram in a row:
    /// rebind the slot.
    Rebind,
}

impl SlotAuth {
    /// Checks a user datagram (`covered` = packet bytes, `tag`) with header `seq`
    /// arriving from `from`, which is the slot's bound address or not (`from_bound`).
    /// On success the replay window has accepted `seq`. On failure returns the
    /// counter name.
    pub fn admit(
        &mut self,
        covered: &[u8],
        tag: &[u8; TAG_LEN],
        seq: u64,
        from: SocketAddr,
        from_bound: bool,
    ) -> Result<Admit, &'static str> {
        let pick = |bound: &'static str| if from_bound { bound } else { WRONG_SOURCE };
        if let Err(_replay) = self.rx.check(seq) {
            // An authentic duplicate from the bound address proves that path alive: a
            // pending rebind was a copier's race (module docs). Verified only when a
            // rebind is pending, so a replay flood costs no MAC otherwise.
            if from_bound && self.candidate.is_some() && self.keys.up.verify(&[covered], tag) {
                self.candidate = None;
            }
            return Err(pick(REPLAYED));
        }
        if !self.keys.up.verify(&[covered], tag) {
            return Err(pick(BAD_TAG));
        }
        if !from_bound && !self.rx.is_beyond(seq) {
            return Err(WRONG_SOURCE);
        }
        self.rx.accept(seq);
        if from_bound {
            self.candidate = None;
            return Ok(Admit::Bound);
        }
        let n = match self.candidate {
            Some((a, n)) if a == from => n + 1,
            _ => 1,
        };
        if n >= REBIND_AFTER {
            self.candidate = None;
            Ok(Admit::Rebind)
        } else {
            self.candidate = Some((from, n));
            Ok(Admit::Candidate)
        }
    }

    /// Appends the tag (server → client key) to the packet in `buf[..len]`.
    pub fn seal_down(&self, buf: &mut [u8], len: usize) -> Option<usize> {
        seal(&self.keys.down, buf, len).ok()
    }
}

/// The server's secret and handshake key.
#[derive(Debug, Clone)]
pub struct Gate {
    secret: Secret,
    hs: MacKey,
}

impl Gate {
    /// A gate for `secret`.
    pub fn new(secret: Secret) -> Gate {
        Gate {
            hs: secret.handshake_key(),
            secret,
        }
    }

    /// Verifies a Join (`covered` = its packet bytes; `nonce` = its token without the
    /// cookie, [`protocol::cookie::split_token`]) and returns the client nonce.
    pub fn open_join(
        &self,
        covered: &[u8],
        tag: &[u8; TAG_LEN],
        nonce: &[u8],
    ) -> Result<Nonce, &'static str> {
        let nonce: Nonce = nonce.try_into().map_err(|_| BAD_JOIN)?;
        if self.hs.verify(&[covered], tag) {
            Ok(nonce)
        } else {
            Err(BAD_JOIN)
        }
    }

    /// Keys of a slot joined with `nonce_c`, answered with `nonce_s`.
    pub fn slot_auth(
        &self,
        nonce_c: Nonce,
        nonce_s: Nonce,
        session_id: u64,
        slot: Slot,
    ) -> SlotAuth {
        SlotAuth {
            nonce_c,
            nonce_s,
            keys: self
                .secret
                .session_keys(&nonce_c, &nonce_s, session_id, slot),
            rx: ReplayWindow::new(),
            candidate: None,
        }
    }

    /// Seals a Welcome in `buf[..len]`: appends the server nonce and the handshake tag
    /// bound to the client nonce.
    pub fn seal_welcome(&self, a: &SlotAuth, buf: &mut [u8], len: usize) -> Option<usize> {
        seal_with(&self.hs, buf, len, &a.nonce_s, &a.nonce_c).ok()
    }

    /// Seals a Reject answering a Join whose tag verified (bound to its nonce).
    pub fn seal_reject(&self, nonce_c: &Nonce, buf: &mut [u8], len: usize) -> Option<usize> {
        seal_with(&self.hs, buf, len, &[], nonce_c).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gate() -> (Gate, SlotAuth, SessionKeys) {
        let s = Secret::new(b"test secret".to_vec()).unwrap();
        let g = Gate::new(s.clone());
        let a = g.slot_auth([1; 16], [2; 16], 1, Slot::One);
        let k = s.session_keys(&[1; 16], &[2; 16], 1, Slot::One);
        (g, a, k)
    }

    fn sealed(k: &SessionKeys, seq: u8) -> ([u8; 80], usize) {
        let mut b = [seq; 80];
        let n = seal(&k.up, &mut b, 60).unwrap();
        (b, n)
    }

    const A: SocketAddr = SocketAddr::new(std::net::IpAddr::V4(std::net::Ipv4Addr::LOCALHOST), 1);
    const B: SocketAddr = SocketAddr::new(std::net::IpAddr::V4(std::net::Ipv4Addr::LOCALHOST), 2);

    /// `admit` of the sealed packet numbered `seq` (from A if `bound`, else B).
    fn try_seq(
        a: &mut SlotAuth,
        k: &SessionKeys,
        seq: u8,
        bound: bool,
    ) -> Result<Admit, &'static str> {
        let (b, n) = sealed(k, seq);
        let (cov, tag) = protocol::auth::split_tag(&b[..n]).unwrap();
        a.admit(cov, tag, seq as u64, if bound { A } else { B }, bound)
    }

    #[test]
    fn admits_once_and_rebinds_only_forward() {
        let (_, mut a, k) = gate();
        let (b, n) = sealed(&k, 5);
        let (cov, tag) = protocol::auth::split_tag(&b[..n]).unwrap();
        assert_eq!(a.admit(cov, tag, 5, A, true), Ok(Admit::Bound));
        assert_eq!(a.admit(cov, tag, 5, A, true), Err(REPLAYED));
        assert_eq!(a.admit(cov, tag, 5, B, false), Err(WRONG_SOURCE));
        // An old but unseen seq from a new address: valid tag, not beyond the edge.
        assert_eq!(try_seq(&mut a, &k, 3, false), Err(WRONG_SOURCE));
        assert_eq!(try_seq(&mut a, &k, 3, true), Ok(Admit::Bound));
        let (b9, n9) = sealed(&k, 9);
        let (c9, t9) = protocol::auth::split_tag(&b9[..n9]).unwrap();
        let mut bad = *t9;
        bad[0] ^= 1;
        assert_eq!(a.admit(c9, &bad, 9, A, true), Err(BAD_TAG));
        assert_eq!(a.admit(c9, &bad, 9, B, false), Err(WRONG_SOURCE));
        assert_eq!(a.admit(c9, t9, 9, B, false), Ok(Admit::Candidate));
        assert_eq!(try_seq(&mut a, &k, 10, false), Ok(Admit::Candidate));
        assert_eq!(try_seq(&mut a, &k, 11, false), Ok(Admit::Rebind));
    }

    #[test]
    fn a_copier_that_wins_one_race_does_not_move_the_slot() {
        let (_, mut a, k) = gate();
        assert_eq!(try_seq(&mut a, &k, 1, true), Ok(Admit::Bound));
        for s in 2..40u8 {
            // The copy of packet s reaches the server first, then the original.
            assert_eq!(
                try_seq(&mut a, &k, s, false),
                Ok(Admit::Candidate),
                "seq {s}"
            );
            assert_eq!(try_seq(&mut a, &k, s, true), Err(REPLAYED));
        }
        // Two races won in a row, then a real packet from the bound address.
        assert_eq!(try_seq(&mut a, &k, 40, false), Ok(Admit::Candidate));
        assert_eq!(try_seq(&mut a, &k, 41, false), Ok(Admit::Candidate));
        assert_eq!(try_seq(&mut a, &k, 42, true), Ok(Admit::Bound));
        assert_eq!(try_seq(&mut a, &k, 43, false), Ok(Admit::Candidate));
        // A forged duplicate from the bound address proves nothing.
        let (b, n) = sealed(&k, 42);
        let (cov, tag) = protocol::auth::split_tag(&b[..n]).unwrap();
        let mut bad = *tag;
        bad[3] ^= 0x10;
        assert_eq!(a.admit(cov, &bad, 42, A, true), Err(REPLAYED));
        assert_eq!(try_seq(&mut a, &k, 44, false), Ok(Admit::Candidate));
        assert_eq!(try_seq(&mut a, &k, 45, false), Ok(Admit::Rebind));
    }

    #[test]
    fn join_needs_the_secret_and_a_nonce() {
        let (g, _, _) = gate();
        let join = [7u8; 16];
        let hs = Secret::new(b"test secret".to_vec())
            .unwrap()
            .handshake_key();
        let t = hs.tag(&[b"packet"]);
        assert_eq!(g.open_join(b"packet", &t, &join), Ok([7; 16]));
        let wrong = Secret::new(b"guess".to_vec()).unwrap().handshake_key();
        assert_eq!(
            g.open_join(b"packet", &wrong.tag(&[b"packet"]), &join),
            Err(BAD_JOIN)
        );
        assert_eq!(g.open_join(b"packet", &t, &join[..15]), Err(BAD_JOIN));
    }
}
