//! Property tests of `protocol::auth`: the replay window against a reference model,
//! seal/open round trips, tamper detection, and no panics on arbitrary input.
//! proptest prints the failing input and persists its seed on failure.

use proptest::prelude::*;
use protocol::auth::*;
use std::collections::BTreeSet;

/// Reference: accept iff unseen and not more than 63 below the newest accepted.
fn model_accepts(seen: &BTreeSet<u64>, seq: u64) -> bool {
    match seen.iter().next_back() {
        None => true,
        Some(&top) => !seen.contains(&seq) && (seq > top || top - seq < WINDOW),
    }
}

fn key(b: u8) -> MacKey {
    MacKey::new(&[b; 32])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2048))]

    #[test]
    fn replay_window_matches_the_model(
        base in any::<u64>(),
        steps in proptest::collection::vec((0u64..200, any::<bool>()), 1..300),
    ) {
        let mut w = ReplayWindow::new();
        let mut seen = BTreeSet::new();
        for (off, verified) in steps {
            // Sequence numbers around a moving base, sometimes behind, sometimes ahead.
            let seq = base.wrapping_add(off);
            let expect = model_accepts(&seen, seq);
            prop_assert_eq!(w.check(seq).is_ok(), expect, "seq {}", seq);
            // Only packets whose MAC verified move the window.
            if expect && verified {
                w.accept(seq);
                seen.insert(seq);
            }
            prop_assert_eq!(w.top(), seen.iter().next_back().copied());
        }
    }

    #[test]
    fn seal_open_round_trip_and_every_bit_flip_fails(
        packet in proptest::collection::vec(any::<u8>(), 40..200),
        k in any::<u8>(),
        flip in any::<proptest::sample::Index>(),
        bit in 0u8..8,
    ) {
        let mut buf = vec![0u8; packet.len() + TAG_LEN];
        buf[..packet.len()].copy_from_slice(&packet);
        let n = seal(&key(k), &mut buf, packet.len()).unwrap();
        prop_assert_eq!(open(&key(k), &buf[..n]).unwrap(), &packet[..]);
        prop_assert_eq!(open(&key(k.wrapping_add(1)), &buf[..n]), Err(AuthError::BadTag));
        let i = flip.index(n);
        buf[i] ^= 1 << bit;
        prop_assert_eq!(open(&key(k), &buf[..n]), Err(AuthError::BadTag));
    }

    #[test]
    fn open_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..600), p in 0usize..40) {
        let _ = open(&key(1), &bytes);
        let _ = open_with(&key(1), &bytes, p, b"binding");
        let _ = split_tag(&bytes);
    }
}
