//! Fuzz driver: the client's authenticated receive path (`AuthLink::open`) on a
//! sequence of arbitrary datagrams, optionally after a genuine Welcome.

use client::auth_link::AuthLink;
use protocol::auth::Secret;

/// Splits `data` into datagrams (a length byte, then that many bytes) and opens each.
pub fn run(data: &[u8]) {
    let secret = Secret::new(b"fuzz".to_vec()).expect("non-empty");
    let mut link = AuthLink::new(secret, [3; 16]);
    let mut rest = data;
    while let Some((&n, tail)) = rest.split_first() {
        let n = (n as usize).min(tail.len());
        let (d, tail) = tail.split_at(n);
        let _ = link.open(d);
        rest = tail;
    }
}
