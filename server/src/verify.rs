//! Address verification of Joins (sans-IO; `docs/wire.md`, "Address verification").
//!
//! Until a Join carries a cookie that verifies for its source address, the server's
//! only answer is a [`protocol::Retry`] with a fresh cookie (52 bytes, smaller than
//! any Join), and it keeps no state for that Join. So a Join from a spoofed address
//! cannot make the server reflect more bytes than it received, nor create a session,
//! a recording or keys.

use protocol::auth::MacKey;
use protocol::cookie::{issue, split_token, verify};
use protocol::{encode, Header, Message, Packet, Retry, Sender};
use std::net::SocketAddr;

/// Counter name: a Join without a valid cookie, answered with a Retry.
pub const RETRY_SENT: &str = "join: retry sent (address not verified)";

/// The server's cookie key (32 random bytes drawn at start, never shared).
pub struct AddressCheck {
    key: MacKey,
}

impl std::fmt::Debug for AddressCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("AddressCheck { key: <secret> }")
    }
}

impl AddressCheck {
    /// A check with the cookie key `key`.
    pub fn new(key: &[u8; 32]) -> AddressCheck {
        AddressCheck {
            key: MacKey::new(key),
        }
    }

    /// A check with a key from the OS's CSPRNG.
    pub fn random() -> std::io::Result<AddressCheck> {
        let mut k = [0u8; 32];
        getrandom::fill(&mut k).map_err(|e| std::io::Error::other(e.to_string()))?;
        Ok(AddressCheck::new(&k))
    }

    /// Checks the cookie at the end of a Join's `token` (after `prefix_len` bytes: 16,
    /// the client nonce, with a secret; 0 without) for source `from` at server clock
    /// `now_ms`. `Ok(prefix)`: the address is verified and `prefix` is the token
    /// without the cookie. `Err(retry)`: not verified; `retry` is the encoded Retry
    /// datagram (for session `sid`) to send back, and nothing else may be sent.
    pub fn check<'t>(
        &self,
        token: &'t [u8],
        prefix_len: usize,
        from: SocketAddr,
        now_ms: u64,
        sid: u64,
    ) -> Result<&'t [u8], Vec<u8>> {
        match split_token(token, prefix_len) {
            (head, Some(c)) if verify(&self.key, &c, from, now_ms) => Ok(head),
            _ => Err(self.retry(from, now_ms, sid)),
        }
    }

    /// The encoded Retry for `from` at `now_ms`.
    fn retry(&self, from: SocketAddr, now_ms: u64, sid: u64) -> Vec<u8> {
        let p = Packet::new(
            Header {
                sender: Sender::Server,
                session_id: sid,
                tick: 0,
                seq: 0,
                config_hash: 0,
            },
            Message::Retry(Retry {
                cookie: issue(&self.key, from, now_ms),
            }),
        );
        encode(&p).expect("a Retry always encodes: fixed size, no floats")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::cookie::join_token;

    const A: &str = "127.0.0.1:5000";
    const B: &str = "127.0.0.1:5001";

    fn cookie_of(retry: &[u8]) -> protocol::cookie::Cookie {
        match protocol::decode(retry).unwrap().message {
            Message::Retry(r) => r.cookie,
            m => panic!("not a Retry: {m:?}"),
        }
    }

    #[test]
    fn a_join_passes_only_with_the_cookie_of_its_own_address_and_time() {
        let c = AddressCheck::new(&[5; 32]);
        let a: SocketAddr = A.parse().unwrap();
        let b: SocketAddr = B.parse().unwrap();
        // No cookie: a Retry, no larger than the smallest Join.
        let retry = c.check(&[], 0, a, 1_000, 7).unwrap_err();
        assert_eq!(retry.len(), protocol::RETRY_LEN);
        assert!(retry.len() <= protocol::MIN_JOIN_LEN);
        assert_eq!(protocol::decode(&retry).unwrap().header.session_id, 7);
        let cookie = cookie_of(&retry);
        let token = join_token(None, Some(&cookie));
        assert_eq!(c.check(&token, 0, a, 1_500, 7), Ok(&[][..]));
        // Negative: another address, too late, a wrong cookie, another server.
        assert!(c.check(&token, 0, b, 1_500, 7).is_err(), "other address");
        assert!(
            c.check(&token, 0, a, 19_999, 7).is_ok(),
            "next bucket: still ok"
        );
        assert!(c.check(&token, 0, a, 20_000, 7).is_err(), "expired");
        let mut wrong = token.clone();
        wrong[0] ^= 0x80;
        assert!(c.check(&wrong, 0, a, 1_500, 7).is_err(), "wrong cookie");
        assert!(AddressCheck::new(&[6; 32])
            .check(&token, 0, a, 1_500, 7)
            .is_err());
        // With a secret the nonce comes first and is handed back without the cookie.
        let n = [9u8; 16];
        let token = join_token(Some(&n), Some(&cookie));
        assert_eq!(c.check(&token, 16, a, 1_500, 7), Ok(&n[..]));
        assert!(c.check(&n, 16, a, 1_500, 7).is_err(), "nonce only");
    }
}
