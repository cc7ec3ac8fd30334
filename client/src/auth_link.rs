//! The client's side of packet authentication: the Join nonce, the keys learned from
//! the Welcome, sealing uplinks and opening (and de-duplicating) the server's
//! datagrams. Sans-IO apart from [`random_nonce`] and [`random_secret_hex`], which
//! read the OS's CSPRNG.

use protocol::auth::{
    open, open_with, seal, MacKey, Nonce, ReplayWindow, Secret, SessionKeys, NONCE_LEN,
};
use protocol::{decode, decode_header, Message, MessageKind, Packet, Reject};

/// 16 bytes from the OS's CSPRNG.
pub fn random_nonce() -> std::io::Result<Nonce> {
    let mut n = [0u8; NONCE_LEN];
    getrandom::fill(&mut n).map_err(|e| std::io::Error::other(e.to_string()))?;
    Ok(n)
}

/// A fresh 32-byte secret as 64 hex digits (what `hapticnet run` gives its children).
pub fn random_secret_hex() -> std::io::Result<String> {
    let mut b = [0u8; 32];
    getrandom::fill(&mut b).map_err(|e| std::io::Error::other(e.to_string()))?;
    Ok(protocol::auth::hex(&b))
}

/// Why a datagram from the server was not taken.
#[derive(Debug, Clone, PartialEq)]
pub enum Refused {
    /// A Reject that does not verify (e.g. the server's answer to a Join made with the
    /// wrong secret): advisory only, since anyone could have sent it.
    UnverifiedReject(Reject),
    /// Dropped, with a fixed reason name.
    Dropped(&'static str),
}

/// One client's authentication state.
#[derive(Debug)]
pub struct AuthLink {
    secret: Secret,
    hs: MacKey,
    nonce_c: Nonce,
    keys: Option<SessionKeys>,
    rx: ReplayWindow,
}

impl AuthLink {
    /// A link for `secret` with the client nonce `nonce_c`.
    pub fn new(secret: Secret, nonce_c: Nonce) -> AuthLink {
        AuthLink {
            hs: secret.handshake_key(),
            secret,
            nonce_c,
            keys: None,
            rx: ReplayWindow::new(),
        }
    }

    /// The Join token: the client nonce, then the server's address cookie once a
    /// Retry brought one (`docs/wire.md`, "Address verification").
    pub fn token(&self, cookie: Option<&protocol::cookie::Cookie>) -> Vec<u8> {
        protocol::cookie::join_token(Some(&self.nonce_c), cookie)
    }

    /// Seals the encoded Join in `buf[..len]` with the handshake key.
    pub fn seal_join(&self, buf: &mut [u8], len: usize) -> Option<usize> {
        seal(&self.hs, buf, len).ok()
    }

    /// Seals an encoded packet to the server; `None` before the Welcome gave keys.
    pub fn seal_up(&self, buf: &mut [u8], len: usize) -> Option<usize> {
        seal(&self.keys.as_ref()?.up, buf, len).ok()
    }

    /// Verifies and decodes one datagram from the server. A Welcome (bound to our
    /// nonce) installs the session keys; everything else after it must verify under
    /// the server → client key with a fresh `seq`. Allocation-free for Downlinks.
    pub fn open(&mut self, d: &[u8]) -> Result<Packet, Refused> {
        let drop = |e: &'static str| Refused::Dropped(e);
        let (h, kind) = decode_header(d).map_err(|e| drop(e.name()))?;
        match kind {
            MessageKind::Welcome => {
                let (p, ns) =
                    open_with(&self.hs, d, NONCE_LEN, &self.nonce_c).map_err(|e| drop(e.name()))?;
                let pkt = decode(p).map_err(|e| drop(e.name()))?;
                if let (Message::Welcome(w), None) = (&pkt.message, &self.keys) {
                    let ns: Nonce = ns.try_into().map_err(|_| drop("auth: missing tag"))?;
                    self.keys =
                        Some(
                            self.secret
                                .session_keys(&self.nonce_c, &ns, h.session_id, w.slot),
                        );
                }
                Ok(pkt)
            }
            // Never authenticated (the server has no verified Join to bind it to); a
            // forged one only costs one more Join.
            MessageKind::Retry => decode(d).map_err(|e| drop(e.name())),
            MessageKind::Reject => match open_with(&self.hs, d, 0, &self.nonce_c) {
                Ok((p, _)) => decode(p).map_err(|e| drop(e.name())),
                Err(_) => match decode(d) {
                    Ok(Packet {
                        message: Message::Reject(r),
                        ..
                    }) => Err(Refused::UnverifiedReject(r)),
                    _ => Err(drop("auth: bad tag")),
                },
            },
            _ => {
                let keys = self.keys.as_ref().ok_or(drop("auth: no keys yet"))?;
                self.rx.check(h.seq).map_err(|_| drop("auth: replayed"))?;
                let p = open(&keys.down, d).map_err(|e| drop(e.name()))?;
                let pkt = decode(p).map_err(|e| drop(e.name()))?;
                self.rx.accept(h.seq);
                Ok(pkt)
            }
        }
    }
}
