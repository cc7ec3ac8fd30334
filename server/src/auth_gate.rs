//! The server's side of packet authentication (sans-IO: the shell passes nonces
//! drawn from the OS and the datagram's source address in).
//!
//! Rules (see `docs/wire.md`, "Authentication"):
//! * A Join must carry the client nonce as its 16-byte token and a tag under the
//!   handshake key; otherwise it is refused ("auth: bad join").
//! * Every other datagram from a user must verify under its slot's `up` key, with a
//!   `seq` the slot's replay window accepts. The window moves only after the tag
//!   verified.
//! * **NAT rebinding.** A datagram for a slot from a source address other than the
//!   bound one is accepted only when its tag verifies *and* its `seq` is beyond the
//!   window's right edge (newer than anything accepted); the slot then rebinds to the
//!   new address. Anything else from a wrong address is "auth: wrong source address".

use protocol::auth::{seal, seal_with, MacKey, Nonce, ReplayWindow, Secret, SessionKeys, TAG_LEN};
use protocol::{Join, Slot};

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

/// Keys and replay state of one joined slot.
#[derive(Debug, Clone)]
pub struct SlotAuth {
    /// The client's nonce (its Join token).
    pub nonce_c: Nonce,
    /// The server's nonce (sent after the Welcome).
    pub nonce_s: Nonce,
    keys: SessionKeys,
    rx: ReplayWindow,
}

/// What [`SlotAuth::admit`] decided for an authentic packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admit {
    /// From the bound address.
    Bound,
    /// From a new address, with a valid tag and a fresh `seq`: rebind the slot.
    Rebind,
}

impl SlotAuth {
    /// Checks a user datagram (`covered` = packet bytes, `tag`) with header `seq`
    /// arriving from the bound address (`from_bound`) or not. On success the replay
    /// window has accepted `seq`. On failure returns the counter name.
    pub fn admit(
        &mut self,
        covered: &[u8],
        tag: &[u8; TAG_LEN],
        seq: u64,
        from_bound: bool,
    ) -> Result<Admit, &'static str> {
        let pick = |bound: &'static str| if from_bound { bound } else { WRONG_SOURCE };
        self.rx.check(seq).map_err(|_| pick(REPLAYED))?;
        if !self.keys.up.verify(&[covered], tag) {
            return Err(pick(BAD_TAG));
        }
        if !from_bound && !self.rx.is_beyond(seq) {
            return Err(WRONG_SOURCE);
        }
        self.rx.accept(seq);
        Ok(if from_bound {
            Admit::Bound
        } else {
            Admit::Rebind
        })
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

    /// Verifies a Join (`covered` = its packet bytes) and returns the client nonce.
    pub fn open_join(
        &self,
        covered: &[u8],
        tag: &[u8; TAG_LEN],
        join: &Join,
    ) -> Result<Nonce, &'static str> {
        let nonce: Nonce = join.token.as_slice().try_into().map_err(|_| BAD_JOIN)?;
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

    #[test]
    fn admits_once_and_rebinds_only_forward() {
        let (_, mut a, k) = gate();
        let (b, n) = sealed(&k, 5);
        let (cov, tag) = protocol::auth::split_tag(&b[..n]).unwrap();
        assert_eq!(a.admit(cov, tag, 5, true), Ok(Admit::Bound));
        assert_eq!(a.admit(cov, tag, 5, true), Err(REPLAYED));
        assert_eq!(a.admit(cov, tag, 5, false), Err(WRONG_SOURCE));
        // An old but unseen seq from a new address: valid tag, not beyond the edge.
        let (b3, n3) = sealed(&k, 3);
        let (c3, t3) = protocol::auth::split_tag(&b3[..n3]).unwrap();
        assert_eq!(a.admit(c3, t3, 3, false), Err(WRONG_SOURCE));
        assert_eq!(a.admit(c3, t3, 3, true), Ok(Admit::Bound));
        let (b9, n9) = sealed(&k, 9);
        let (c9, t9) = protocol::auth::split_tag(&b9[..n9]).unwrap();
        let mut bad = *t9;
        bad[0] ^= 1;
        assert_eq!(a.admit(c9, &bad, 9, true), Err(BAD_TAG));
        assert_eq!(a.admit(c9, &bad, 9, false), Err(WRONG_SOURCE));
        assert_eq!(a.admit(c9, t9, 9, false), Ok(Admit::Rebind));
    }

    #[test]
    fn join_needs_the_secret_and_a_nonce() {
        let (g, _, _) = gate();
        let join = Join {
            requested_slot: protocol::SlotRequest::Any,
            token: vec![7; 16],
            client_version: protocol::SoftwareVersion::CURRENT,
        };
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
        let short = Join {
            token: vec![7; 15],
            ..join
        };
        assert_eq!(g.open_join(b"packet", &t, &short), Err(BAD_JOIN));
    }
}
