//! Fuzz driver: every decoder on arbitrary bytes. Shared by the cargo-fuzz target
//! `decode` and the stable proptest `tests/fuzz_drivers.rs`.

/// Runs `decode_header` and `decode`; a packet that decodes must re-encode to exactly
/// the same bytes (the encoding is canonical) and must not panic `validate`.
pub fn run(data: &[u8]) {
    let _ = protocol::decode_header(data);
    if let Ok(p) = protocol::decode(data) {
        let again = protocol::encode(&p).expect("a decoded packet encodes");
        assert_eq!(again, data, "decoding is not canonical");
        let expect = protocol::Expect {
            session_id: p.header.session_id,
            config_hash: p.header.config_hash,
        };
        let _ = protocol::validate(&p.header, p.kind(), &expect);
    }
}
