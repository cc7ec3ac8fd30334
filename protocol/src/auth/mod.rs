//! Per-packet authentication of the UDP stream (sans-IO: no sockets, no clock, no
//! randomness; callers pass nonces in).
//!
//! **MAC choice.** HMAC-SHA256 truncated to 16 bytes (RustCrypto `hmac` + `sha2`, keys
//! from `hkdf`): HKDF is defined over HMAC, so one primitive does both jobs, and
//! Python's standard library (`hmac`, `hashlib`) has all of it, so a third-party
//! client needs no extra package. `docs/wire.md` ("Authentication") specifies it.
//!
//! * [`keys`]: the operator's [`Secret`], the handshake key and the per-slot session
//!   keys ([`SessionKeys`]) derived from the secret and the Join/Welcome nonces.
//! * [`mac`]: [`MacKey`], sealing a datagram (appending the tag) and opening it.
//! * [`replay`]: the 64-entry anti-replay window on the header's `seq`.

pub mod keys;
pub mod mac;
pub mod replay;

pub use keys::{Nonce, Secret, SessionKeys, NONCE_LEN};
pub use mac::{open, open_with, seal, seal_with, split_tag, MacKey, TAG_LEN};
pub use replay::{Replay, ReplayWindow, WINDOW};

/// Lowercase hex of `b` (secrets, certificate fingerprints).
pub fn hex(b: &[u8]) -> String {
    use std::fmt::Write;
    b.iter()
        .fold(String::with_capacity(2 * b.len()), |mut s, x| {
            let _ = write!(s, "{x:02x}");
            s
        })
}

/// Why an authenticated datagram is refused, or a secret is unusable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum AuthError {
    /// The datagram is too short to hold a header and a tag.
    #[error("datagram too short for an authentication tag")]
    MissingTag,
    /// The tag does not verify under the expected key.
    #[error("authentication tag does not verify")]
    BadTag,
    /// The sequence number was already accepted, or is older than the window.
    #[error("replayed packet: {0}")]
    Replayed(Replay),
    /// The output buffer cannot hold the packet and its trailer.
    #[error("buffer of {available} bytes cannot hold {needed}")]
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        available: usize,
    },
    /// The secret is empty.
    #[error("the session secret is empty")]
    EmptySecret,
}

impl AuthError {
    /// A fixed name per variant, for counting refusals without unbounded keys.
    pub const fn name(&self) -> &'static str {
        match self {
            AuthError::MissingTag => "auth: missing tag",
            AuthError::BadTag => "auth: bad tag",
            AuthError::Replayed(_) => "auth: replayed",
            AuthError::BufferTooSmall { .. } => "auth: buffer too small",
            AuthError::EmptySecret => "auth: empty secret",
        }
    }
}

#[cfg(test)]
mod hex_tests {
    #[test]
    fn lowercase_two_digits_per_byte() {
        assert_eq!(super::hex(&[0x00, 0x0a, 0xab, 0xff]), "000aabff");
        assert_eq!(super::hex(&[]), "");
    }
}
