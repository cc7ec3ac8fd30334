//! The wire is exactly bincode 1.3.3's legacy layout: for every message kind, our bytes
//! equal `bincode::serialize` (and `DefaultOptions` with fixint + little-endian) of a
//! serde mirror struct.

mod common;

use common::*;
use proptest::prelude::*;
use protocol::*;

#[test]
fn every_sample_kind_matches_bincode() {
    for kind in MessageKind::ALL {
        let p = sample(kind);
        assert_eq!(encode(&p).unwrap(), bincode_bytes(&p), "{kind:?}");
    }
}

#[test]
fn largest_packets_match_bincode() {
    let long = "é".repeat(MAX_FIELD_BYTES / 2);
    assert_eq!(long.len(), MAX_FIELD_BYTES);
    let mut w = sample(MessageKind::Welcome);
    if let Message::Welcome(m) = &mut w.message {
        m.config.plant = long.clone();
        w.header.config_hash = config_hash(&m.config);
    }
    let bytes = encode(&w).unwrap();
    assert_eq!(bytes.len(), MAX_WELCOME_LEN);
    assert_eq!(bytes.len(), MAX_PACKET_LEN);
    assert_eq!(bytes, bincode_bytes(&w));

    let mut j = sample(MessageKind::Join);
    if let Message::Join(m) = &mut j.message {
        m.token = vec![0xa5; MAX_FIELD_BYTES];
    }
    let bytes = encode(&j).unwrap();
    assert_eq!(bytes.len(), MAX_JOIN_LEN);
    assert_eq!(bytes, bincode_bytes(&j));

    let mut r = sample(MessageKind::Reject);
    if let Message::Reject(m) = &mut r.message {
        m.text = long;
    }
    let bytes = encode(&r).unwrap();
    assert_eq!(bytes.len(), MAX_LEAVE_LEN);
    assert_eq!(bytes, bincode_bytes(&r));
}

#[test]
fn config_hash_is_fnv_of_the_bincode_config() {
    let c = sample_config();
    let bytes = bincode::serialize(&m_config(&c)).unwrap();
    assert_eq!(config_hash(&c), fnv1a64(&bytes));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn any_packet_matches_bincode(p in any_packet()) {
        prop_assert_eq!(encode(&p).unwrap(), bincode_bytes(&p));
    }

    #[test]
    fn any_config_hash_is_fnv_of_bincode(c in config()) {
        let bytes = bincode::serialize(&m_config(&c)).unwrap();
        prop_assert_eq!(config_hash(&c), fnv1a64(&bytes));
    }
}
