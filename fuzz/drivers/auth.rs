//! Fuzz driver: the authentication layer (tag split, open, open with a prefix and a
//! binding, the replay window) on arbitrary bytes.

use protocol::auth::{open, open_with, split_tag, MacKey, ReplayWindow, WINDOW};

/// Opens `data` as a datagram, then drives a replay window with its 8-byte chunks,
/// checking the window's invariants.
pub fn run(data: &[u8]) {
    let key = MacKey::new(&[0x5a; 32]);
    let _ = split_tag(data);
    let _ = open(&key, data);
    let prefix = data.first().map_or(0, |b| (*b % 40) as usize);
    let _ = open_with(&key, data, prefix, b"binding");
    let mut w = ReplayWindow::new();
    for c in data.chunks_exact(9) {
        let seq = u64::from_le_bytes(c[1..9].try_into().expect("8 bytes"));
        let ok = w.check(seq).is_ok();
        let before = w.top();
        if ok && c[0] & 1 == 1 {
            w.accept(seq);
            assert!(w.check(seq).is_err(), "accepted seq accepted again");
            assert_eq!(w.top(), Some(before.map_or(seq, |t| t.max(seq))));
        } else {
            assert_eq!(w.top(), before, "check moved the window");
        }
        if let Some(t) = w.top() {
            if t >= WINDOW {
                assert!(w.check(t - WINDOW).is_err(), "too old accepted");
            }
        }
    }
}
