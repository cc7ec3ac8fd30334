//! The address-verification cookie (`docs/wire.md`, "Address verification").
//!
//! A server answers a Join from an address it has not verified with a [`Retry`]
//! carrying a cookie, and keeps no state for it. The client sends the Join again with
//! the cookie appended to its token; a Join whose cookie verifies for its source
//! address proves that the sender receives at that address, and only such a Join gets
//! a Welcome or a Reject. So until an address is verified the server's only answer is
//! a Retry of [`RETRY_LEN`](crate::RETRY_LEN) = 52 bytes, smaller than the smallest
//! Join (87 bytes): a spoofed Join cannot make the server reflect more bytes at a
//! victim than the attacker sent (before the cookie, a Welcome was 4.8x its Join).
//!
//! ```text
//! cookie = HMAC-SHA256(K_cookie, "hapticnet/1 cookie" || ip || port (u16 LE) || bucket (u64 LE))[0:12]
//! ```
//!
//! `K_cookie` is 32 random bytes the server draws at start and never shares; `ip` is
//! the 4 bytes of an IPv4 or the 16 bytes of an IPv6 source address; `bucket` is the
//! server's clock divided by [`COOKIE_BUCKET_MS`]. A cookie verifies in its own bucket
//! and the next one, so it lives between 10 and 20 s. 12 bytes (96 bits) is the usual
//! HMAC truncation for short-lived authenticators (HMAC-SHA-256-96 style); guessing
//! one for a given address and bucket takes 2^95 tries on average.
//!
//! Sans-IO: the caller passes the key, the address and its own clock in ms.
//!
//! Token layout (the Join's `token` field): with a session secret, the 16-byte
//! client nonce, then the cookie if the client has one (16 or 28 bytes); without a
//! secret, the cookie alone (0 or 12 bytes).

use crate::auth::MacKey;
use crate::COOKIE_LEN;
use std::net::SocketAddr;

/// One address-verification cookie.
pub type Cookie = [u8; COOKIE_LEN];

/// Length of a cookie's time bucket, ms; a cookie verifies in its bucket and the
/// next, so it lives 10–20 s (more than any Join's round trip, short enough that a
/// captured cookie soon stops working).
pub const COOKIE_BUCKET_MS: u64 = 10_000;

/// Domain separation of the cookie MAC.
pub const COOKIE_LABEL: &[u8] = b"hapticnet/1 cookie";

/// Calls `f` with the MAC input parts of `addr`'s cookie in `bucket` (no allocation:
/// a server computes these for every unverified Join, hostile ones included).
fn with_parts<R>(addr: SocketAddr, bucket: u64, f: impl FnOnce(&[&[u8]]) -> R) -> R {
    let (port, b) = (addr.port().to_le_bytes(), bucket.to_le_bytes());
    match addr.ip() {
        std::net::IpAddr::V4(a) => f(&[COOKIE_LABEL, &a.octets(), &port, &b]),
        std::net::IpAddr::V6(a) => f(&[COOKIE_LABEL, &a.octets(), &port, &b]),
    }
}

/// The cookie for `addr` in time bucket `bucket` under `key`.
pub fn cookie_for(key: &MacKey, addr: SocketAddr, bucket: u64) -> Cookie {
    let tag = with_parts(addr, bucket, |parts| key.tag(parts));
    let mut c = [0u8; COOKIE_LEN];
    c.copy_from_slice(&tag[..COOKIE_LEN]);
    c
}

/// The cookie a server at clock `now_ms` hands to `addr`.
pub fn issue(key: &MacKey, addr: SocketAddr, now_ms: u64) -> Cookie {
    cookie_for(key, addr, now_ms / COOKIE_BUCKET_MS)
}

/// True when `cookie` was issued to `addr` in the current or the previous bucket of
/// the clock `now_ms` (constant-time comparison).
pub fn verify(key: &MacKey, cookie: &Cookie, addr: SocketAddr, now_ms: u64) -> bool {
    let b = now_ms / COOKIE_BUCKET_MS;
    let matches = |bucket| with_parts(addr, bucket, |parts| key.verify_prefix(parts, cookie));
    // Both buckets are always computed, so the time taken does not tell which matched.
    let now = matches(b);
    let prev = matches(b.saturating_sub(1)) && b > 0;
    now | prev
}

/// A Join token: the client nonce (with a secret), then the cookie (after a Retry).
pub fn join_token(nonce_c: Option<&crate::auth::Nonce>, cookie: Option<&Cookie>) -> Vec<u8> {
    let mut t = Vec::with_capacity(crate::auth::NONCE_LEN + COOKIE_LEN);
    if let Some(n) = nonce_c {
        t.extend_from_slice(n);
    }
    if let Some(c) = cookie {
        t.extend_from_slice(c);
    }
    t
}

/// Splits a Join token into (the part before the cookie, the cookie): the cookie is
/// the last [`COOKIE_LEN`] bytes when the token is exactly `prefix_len +
/// COOKIE_LEN` long (`prefix_len`: 16 with a secret, 0 without), none otherwise.
pub fn split_token(token: &[u8], prefix_len: usize) -> (&[u8], Option<Cookie>) {
    if token.len() == prefix_len + COOKIE_LEN {
        let (head, c) = token.split_at(prefix_len);
        (head, c.try_into().ok())
    } else {
        (token, None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(b: u8) -> MacKey {
        MacKey::new(&[b; 32])
    }

    fn addr(s: &str) -> SocketAddr {
        s.parse().unwrap()
    }

    #[test]
    fn a_cookie_verifies_for_its_address_within_two_buckets_only() {
        let k = key(1);
        let a = addr("192.0.2.1:4000");
        let c = issue(&k, a, 12_345);
        assert!(verify(&k, &c, a, 12_345));
        assert!(verify(&k, &c, a, 19_999), "same bucket");
        assert!(verify(&k, &c, a, 29_999), "next bucket");
        assert!(!verify(&k, &c, a, 30_000), "expired two buckets on");
        assert!(!verify(&k, &c, a, 9_999), "not valid before its bucket");
        assert!(
            !verify(&k, &c, addr("192.0.2.1:4001"), 12_345),
            "other port"
        );
        assert!(
            !verify(&k, &c, addr("192.0.2.2:4000"), 12_345),
            "other host"
        );
        assert!(!verify(&key(2), &c, a, 12_345), "other server key");
        let mut bad = c;
        bad[COOKIE_LEN - 1] ^= 1;
        assert!(!verify(&k, &bad, a, 12_345), "one bit off");
        assert!(!verify(&k, &[0; COOKIE_LEN], a, 12_345), "all zero");
    }

    #[test]
    fn ipv6_and_ipv4_addresses_get_different_cookies() {
        let k = key(3);
        let v4 = addr("127.0.0.1:7");
        let v6 = addr("[::ffff:127.0.0.1]:7");
        assert_ne!(issue(&k, v4, 0), issue(&k, v6, 0));
        assert!(verify(&k, &issue(&k, v6, 0), v6, 0));
    }

    #[test]
    fn token_layout_round_trips() {
        let n = [7u8; 16];
        let c = [9u8; COOKIE_LEN];
        assert_eq!(join_token(None, None), Vec::<u8>::new());
        let t = join_token(Some(&n), Some(&c));
        assert_eq!(t.len(), 28);
        assert_eq!(split_token(&t, 16), (&n[..], Some(c)));
        assert_eq!(split_token(&join_token(Some(&n), None), 16), (&n[..], None));
        let t = join_token(None, Some(&c));
        assert_eq!(split_token(&t, 0), (&[][..], Some(c)));
        assert_eq!(split_token(&[1, 2, 3], 0), (&[1u8, 2, 3][..], None));
    }
}
