//! HMAC-SHA256 truncated to [`TAG_LEN`] bytes, and the authenticated datagram
//! layout: `packet || prefix || tag`, where the tag covers `packet || prefix ||
//! binding`. The prefix is sent (the server nonce in a Welcome); the binding is
//! not (the client nonce a Welcome or Reject answers). Allocation-free.

use super::AuthError;
use hmac::{Hmac, KeyInit, Mac};
use sha2::Sha256;

/// Length of the tag at the end of every authenticated datagram, bytes.
pub const TAG_LEN: usize = 16;

/// A keyed HMAC-SHA256 state, ready to clone per packet (the key is hashed once).
/// `Debug` never shows the key.
#[derive(Clone)]
pub struct MacKey(Hmac<Sha256>);

impl std::fmt::Debug for MacKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("MacKey(redacted)")
    }
}

impl MacKey {
    /// A key of these 32 bytes.
    pub fn new(key: &[u8; 32]) -> MacKey {
        MacKey(Hmac::<Sha256>::new_from_slice(key).expect("HMAC takes any key length"))
    }

    fn keyed(&self, parts: &[&[u8]]) -> Hmac<Sha256> {
        let mut m = self.0.clone();
        for p in parts {
            m.update(p);
        }
        m
    }

    /// The first [`TAG_LEN`] bytes of HMAC-SHA256 over the concatenated `parts`.
    pub fn tag(&self, parts: &[&[u8]]) -> [u8; TAG_LEN] {
        let full = self.keyed(parts).finalize().into_bytes();
        let mut t = [0u8; TAG_LEN];
        t.copy_from_slice(&full[..TAG_LEN]);
        t
    }

    /// Does `tag` equal [`MacKey::tag`] of `parts`? Constant time in the tag bytes.
    pub fn verify(&self, parts: &[&[u8]], tag: &[u8; TAG_LEN]) -> bool {
        self.verify_prefix(parts, tag)
    }

    /// Is `tag` the first `tag.len()` bytes of HMAC-SHA256 over `parts` (any length
    /// from 1 to 32: a tag, an address cookie)? Constant time in the tag bytes.
    pub fn verify_prefix(&self, parts: &[&[u8]], tag: &[u8]) -> bool {
        self.keyed(parts).verify_truncated_left(tag).is_ok()
    }
}

/// Appends `prefix` and the tag over `buf[..len] || prefix || binding` after the
/// packet in `buf[..len]`; returns the datagram length `len + prefix.len() + TAG_LEN`.
pub fn seal_with(
    key: &MacKey,
    buf: &mut [u8],
    len: usize,
    prefix: &[u8],
    binding: &[u8],
) -> Result<usize, AuthError> {
    let needed = len + prefix.len() + TAG_LEN;
    if buf.len() < needed {
        return Err(AuthError::BufferTooSmall {
            needed,
            available: buf.len(),
        });
    }
    buf[len..len + prefix.len()].copy_from_slice(prefix);
    let body_end = len + prefix.len();
    let t = key.tag(&[&buf[..body_end], binding]);
    buf[body_end..needed].copy_from_slice(&t);
    Ok(needed)
}

/// [`seal_with`] without prefix or binding: the datagram is `packet || tag`.
pub fn seal(key: &MacKey, buf: &mut [u8], len: usize) -> Result<usize, AuthError> {
    seal_with(key, buf, len, &[], &[])
}

/// Splits a datagram into what the tag covers and the tag. Fails when it is too short
/// to hold a packet header and a tag.
pub fn split_tag(datagram: &[u8]) -> Result<(&[u8], &[u8; TAG_LEN]), AuthError> {
    if datagram.len() < crate::HEADER_LEN + TAG_LEN {
        return Err(AuthError::MissingTag);
    }
    let (body, tag) = datagram.split_at(datagram.len() - TAG_LEN);
    let tag = tag.try_into().map_err(|_| AuthError::MissingTag)?;
    Ok((body, tag))
}

/// Verifies a datagram sealed by [`seal_with`] with a `prefix_len`-byte prefix and
/// this `binding`; returns `(packet, prefix)`.
pub fn open_with<'a>(
    key: &MacKey,
    datagram: &'a [u8],
    prefix_len: usize,
    binding: &[u8],
) -> Result<(&'a [u8], &'a [u8]), AuthError> {
    let (covered, tag) = split_tag(datagram)?;
    if covered.len() < crate::HEADER_LEN + prefix_len {
        return Err(AuthError::MissingTag);
    }
    if !key.verify(&[covered, binding], tag) {
        return Err(AuthError::BadTag);
    }
    Ok(covered.split_at(covered.len() - prefix_len))
}

/// Verifies a datagram sealed by [`seal`]; returns the packet bytes.
pub fn open<'a>(key: &MacKey, datagram: &'a [u8]) -> Result<&'a [u8], AuthError> {
    open_with(key, datagram, 0, &[]).map(|(p, _)| p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(b: u8) -> MacKey {
        MacKey::new(&[b; 32])
    }

    /// RFC 4231 test case 2 ("Jefe"), truncated: pins HMAC-SHA256.
    #[test]
    fn rfc4231_case_2() {
        let m = MacKey(Hmac::<Sha256>::new_from_slice(b"Jefe").unwrap());
        let t = m.tag(&[b"what do ya want ", b"for nothing?"]);
        assert_eq!(
            t,
            [
                0x5b, 0xdc, 0xc1, 0x46, 0xbf, 0x60, 0x75, 0x4e, 0x6a, 0x04, 0x24, 0x26, 0x08, 0x95,
                0x75, 0xc7
            ]
        );
    }

    #[test]
    fn seal_open_round_trip_and_tamper() {
        let mut buf = [0u8; 128];
        for (i, b) in buf[..60].iter_mut().enumerate() {
            *b = i as u8;
        }
        let n = seal(&key(1), &mut buf, 60).unwrap();
        assert_eq!(n, 60 + TAG_LEN);
        assert_eq!(open(&key(1), &buf[..n]).unwrap(), &buf[..60]);
        assert_eq!(open(&key(2), &buf[..n]), Err(AuthError::BadTag));
        for i in 0..n {
            let mut t = buf;
            t[i] ^= 0x80;
            assert_eq!(open(&key(1), &t[..n]), Err(AuthError::BadTag), "byte {i}");
        }
        assert_eq!(open(&key(1), &buf[..n - 1]), Err(AuthError::BadTag));
        assert_eq!(open(&key(1), &buf[..40]), Err(AuthError::MissingTag));
    }

    #[test]
    fn prefix_is_sent_binding_is_not() {
        let mut buf = [7u8; 128];
        let n = seal_with(&key(3), &mut buf, 50, &[9; 16], b"client").unwrap();
        assert_eq!(n, 50 + 16 + TAG_LEN);
        let (p, pre) = open_with(&key(3), &buf[..n], 16, b"client").unwrap();
        assert_eq!((p.len(), pre), (50, &[9u8; 16][..]));
        assert_eq!(
            open_with(&key(3), &buf[..n], 16, b"other!"),
            Err(AuthError::BadTag)
        );
    }

    #[test]
    fn small_buffer() {
        let mut buf = [0u8; 60];
        assert!(matches!(
            seal(&key(1), &mut buf, 50),
            Err(AuthError::BufferTooSmall { needed: 66, .. })
        ));
    }
}
