//! The key schedule: operator secret → handshake key, and secret + nonces → the two
//! directional keys of one slot.
//!
//! ```text
//! K_hs   = HKDF-SHA256(salt = "hapticnet/1 handshake", ikm = S, info = "", L = 32)
//! PRK    = HKDF-Extract(salt = nonce_c || nonce_s, ikm = S)
//! K_up   = HKDF-Expand(PRK, "hapticnet/1 up"   || session_id (u64 LE) || slot (u8), 32)
//! K_down = HKDF-Expand(PRK, "hapticnet/1 down" || session_id (u64 LE) || slot (u8), 32)
//! ```

use super::mac::MacKey;
use super::AuthError;
use crate::message::Slot;
use hkdf::Hkdf;
use sha2::Sha256;

/// Length of the client's (Join) and the server's (Welcome) nonce, bytes.
pub const NONCE_LEN: usize = 16;

/// A per-session nonce; the caller draws it from a CSPRNG.
pub type Nonce = [u8; NONCE_LEN];

/// HKDF salt of the handshake key.
pub const HANDSHAKE_SALT: &[u8] = b"hapticnet/1 handshake";
/// HKDF info prefix of the client → server key.
pub const UP_INFO: &[u8] = b"hapticnet/1 up";
/// HKDF info prefix of the server → client key.
pub const DOWN_INFO: &[u8] = b"hapticnet/1 down";

/// The session secret the operator gives both users. Never sent on the wire; its
/// `Debug` output is redacted.
#[derive(Clone, PartialEq, Eq)]
pub struct Secret(Vec<u8>);

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Secret({} bytes, redacted)", self.0.len())
    }
}

/// The two keys of one slot: `up` authenticates client → server, `down` server →
/// client.
#[derive(Debug, Clone)]
pub struct SessionKeys {
    /// Client → server key.
    pub up: MacKey,
    /// Server → client key.
    pub down: MacKey,
}

fn expand(prk: &Hkdf<Sha256>, label: &[u8], session_id: u64, slot: Slot) -> [u8; 32] {
    let mut okm = [0u8; 32];
    let sid = session_id.to_le_bytes();
    let s = [slot.code()];
    prk.expand_multi_info(&[label, &sid, &s], &mut okm)
        .expect("32 bytes is a valid HKDF-SHA256 output length");
    okm
}

impl Secret {
    /// A secret of these bytes (e.g. the UTF-8 of a passphrase). Must not be empty.
    pub fn new(bytes: impl Into<Vec<u8>>) -> Result<Secret, AuthError> {
        let v = bytes.into();
        if v.is_empty() {
            Err(AuthError::EmptySecret)
        } else {
            Ok(Secret(v))
        }
    }

    /// Length of the secret, bytes.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Always false: an empty secret cannot be built.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The raw 32 bytes of the handshake key (for golden vectors and other clients).
    pub fn handshake_key_bytes(&self) -> [u8; 32] {
        let hk = Hkdf::<Sha256>::new(Some(HANDSHAKE_SALT), &self.0);
        let mut okm = [0u8; 32];
        hk.expand(&[], &mut okm)
            .expect("32 bytes is a valid HKDF-SHA256 output length");
        okm
    }

    /// The handshake key: authenticates Join, Welcome and handshake Rejects.
    pub fn handshake_key(&self) -> MacKey {
        MacKey::new(&self.handshake_key_bytes())
    }

    /// The raw bytes of the slot's `(up, down)` keys.
    pub fn session_key_bytes(
        &self,
        nonce_c: &Nonce,
        nonce_s: &Nonce,
        session_id: u64,
        slot: Slot,
    ) -> ([u8; 32], [u8; 32]) {
        let mut salt = [0u8; 2 * NONCE_LEN];
        salt[..NONCE_LEN].copy_from_slice(nonce_c);
        salt[NONCE_LEN..].copy_from_slice(nonce_s);
        let prk = Hkdf::<Sha256>::new(Some(&salt), &self.0);
        (
            expand(&prk, UP_INFO, session_id, slot),
            expand(&prk, DOWN_INFO, session_id, slot),
        )
    }

    /// The slot's session keys, from both nonces of its Join/Welcome exchange.
    pub fn session_keys(
        &self,
        nonce_c: &Nonce,
        nonce_s: &Nonce,
        session_id: u64,
        slot: Slot,
    ) -> SessionKeys {
        let (up, down) = self.session_key_bytes(nonce_c, nonce_s, session_id, slot);
        SessionKeys {
            up: MacKey::new(&up),
            down: MacKey::new(&down),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_secret_is_refused() {
        assert_eq!(Secret::new(Vec::new()), Err(AuthError::EmptySecret));
    }

    #[test]
    fn debug_is_redacted() {
        let s = Secret::new(b"hunter2".to_vec()).unwrap();
        assert!(!format!("{s:?}").contains("hunter2"));
    }

    #[test]
    fn keys_differ_by_direction_slot_session_and_nonce() {
        let s = Secret::new(b"k".to_vec()).unwrap();
        let (a_up, a_down) = s.session_key_bytes(&[1; 16], &[2; 16], 1, Slot::One);
        assert_ne!(a_up, a_down);
        let (b_up, _) = s.session_key_bytes(&[1; 16], &[2; 16], 1, Slot::Two);
        assert_ne!(a_up, b_up);
        let (c_up, _) = s.session_key_bytes(&[1; 16], &[2; 16], 2, Slot::One);
        assert_ne!(a_up, c_up);
        let (d_up, _) = s.session_key_bytes(&[1; 16], &[3; 16], 1, Slot::One);
        assert_ne!(a_up, d_up);
        let other = Secret::new(b"l".to_vec()).unwrap();
        assert_ne!(s.handshake_key_bytes(), other.handshake_key_bytes());
        assert_ne!(
            other.session_key_bytes(&[1; 16], &[2; 16], 1, Slot::One).0,
            a_up
        );
    }

    /// RFC 5869 test case 1, to pin the HKDF usage.
    #[test]
    fn hkdf_rfc5869_case_1() {
        let ikm = [0x0b; 22];
        let salt: Vec<u8> = (0..=0x0c).collect();
        let info: Vec<u8> = (0xf0..=0xf9).collect();
        let hk = Hkdf::<Sha256>::new(Some(&salt), &ikm);
        let mut okm = [0u8; 42];
        hk.expand(&info, &mut okm).unwrap();
        assert_eq!(okm[..4], [0x3c, 0xb2, 0x5f, 0x25]);
        assert_eq!(okm[38..], [0x87, 0x18, 0x58, 0x65]);
    }
}
