//! Property tests: round trips of every kind, canonical encoding, and a decoder that
//! never panics on any input.

mod common;

use common::*;
use proptest::prelude::*;
use protocol::*;

/// Encodes, decodes, and re-encodes; the value and the bytes must survive.
fn round_trip(p: &Packet) -> Result<(), TestCaseError> {
    let bytes = encode(p).unwrap();
    prop_assert_eq!(bytes.len(), p.encoded_len());
    if let Some(n) = p.kind().fixed_len() {
        prop_assert_eq!(bytes.len(), n);
    }
    let mut buf = [0u8; MAX_PACKET_LEN];
    let n = encode_into(p, &mut buf).unwrap();
    prop_assert_eq!(&buf[..n], &bytes[..]);
    let back = decode(&bytes).unwrap();
    prop_assert_eq!(&back, p);
    prop_assert_eq!(encode(&back).unwrap(), bytes);
    Ok(())
}

macro_rules! round_trip_kind {
    ($($name:ident => $kind:expr),* $(,)?) => {
        proptest! {
            #![proptest_config(ProptestConfig::with_cases(256))]
            $(
                #[test]
                fn $name(p in packet_of($kind)) {
                    round_trip(&p)?;
                }
            )*
        }
    };
}

round_trip_kind! {
    round_trip_join => MessageKind::Join,
    round_trip_welcome => MessageKind::Welcome,
    round_trip_start => MessageKind::Start,
    round_trip_leave => MessageKind::Leave,
    round_trip_heartbeat => MessageKind::Heartbeat,
    round_trip_reject => MessageKind::Reject,
    round_trip_retry => MessageKind::Retry,
    round_trip_uplink => MessageKind::Uplink,
    round_trip_downlink => MessageKind::Downlink,
}

/// If `bytes` decode at all, they are the canonical encoding of what they decode to.
fn decode_is_canonical(bytes: &[u8]) -> Result<(), TestCaseError> {
    let header = decode_header(bytes);
    if let Ok(p) = decode(bytes) {
        prop_assert_eq!(encode(&p).unwrap(), bytes.to_vec());
        prop_assert_eq!(header, Ok((p.header, p.kind())));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        decode_is_canonical(&bytes)?;
    }

    /// Random bodies behind a valid header prefix, so the body decoders get exercised.
    #[test]
    fn random_bodies_never_panic(
        kind in proptest::sample::select(MessageKind::ALL.to_vec()),
        sender in 0u8..3,
        rest in proptest::collection::vec(any::<u8>(), 32..600),
    ) {
        let mut bytes = Vec::new();
        bytes.extend_from_slice(&MAGIC);
        bytes.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
        bytes.push(kind.code());
        bytes.push(sender);
        bytes.extend_from_slice(&rest);
        decode_is_canonical(&bytes)?;
    }

    /// Valid packets with a few bytes overwritten, plus a random cut or extension.
    #[test]
    fn mutated_packets_never_panic(
        p in any_packet(),
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in any::<prop::sample::Index>(),
        mode in 0u8..3,
    ) {
        let mut bytes = encode(&p).unwrap();
        for (i, v) in edits {
            let i = i.index(bytes.len());
            bytes[i] = v;
        }
        match mode {
            0 => {}
            1 => bytes.truncate(cut.index(bytes.len())),
            _ => bytes.extend(std::iter::repeat_n(0u8, cut.index(16) + 1)),
        }
        decode_is_canonical(&bytes)?;
    }

    /// Every strict prefix of a valid packet is refused, and so is any extension.
    #[test]
    fn wrong_lengths_are_refused(p in any_packet(), extra in 1usize..16) {
        let bytes = encode(&p).unwrap();
        for n in 0..bytes.len() {
            prop_assert!(decode(&bytes[..n]).is_err());
        }
        let mut long = bytes.clone();
        long.extend(std::iter::repeat_n(0u8, extra));
        prop_assert_eq!(decode(&long), Err(DecodeError::TrailingBytes));
    }

    /// A NaN or infinity in any float of an uplink/downlink is refused with its field.
    #[test]
    fn non_finite_floats_are_refused(
        p in prop_oneof![packet_of(MessageKind::Uplink), packet_of(MessageKind::Downlink)],
        slot in 0usize..6,
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
    ) {
        let mut bytes = encode(&p).unwrap();
        let at = HEADER_LEN + slot * 8;
        bytes[at..at + 8].copy_from_slice(&bad.to_le_bytes());
        let r = decode(&bytes);
        prop_assert!(matches!(r, Err(DecodeError::NonFinite { .. })), "{:?}", r);
    }
}
