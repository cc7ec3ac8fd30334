//! The cargo-fuzz targets (`fuzz/`) as stable proptests, so CI exercises every
//! decoder and the session/join state machine without nightly. Each driver is the
//! very file the fuzz target includes. proptest prints the failing input and its
//! seed on failure.

#[path = "../fuzz/drivers/auth.rs"]
mod auth;
#[path = "../fuzz/drivers/client_link.rs"]
mod client_link;
#[path = "../fuzz/drivers/decode.rs"]
mod decode;
#[path = "../fuzz/drivers/session_ops.rs"]
mod session_ops;

use proptest::prelude::*;

/// Golden packets with a few bytes overwritten: inputs near valid ones.
fn mutated_golden() -> impl Strategy<Value = Vec<u8>> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/protocol/tests/golden");
    let mut seeds: Vec<Vec<u8>> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "hex").then(|| std::fs::read_to_string(p).ok())?
        })
        .map(|t| {
            t.split_whitespace()
                .map(|h| u8::from_str_radix(h, 16).unwrap())
                .collect()
        })
        .collect();
    seeds.sort();
    (
        proptest::sample::select(seeds),
        proptest::collection::vec((any::<proptest::sample::Index>(), any::<u8>()), 0..4),
        0usize..3,
    )
        .prop_map(|(mut p, edits, cut)| {
            for (i, b) in edits {
                let i = i.index(p.len());
                p[i] = b;
            }
            p.truncate(p.len() - cut.min(p.len()));
            p
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn decode_arbitrary(data in proptest::collection::vec(any::<u8>(), 0..600)) {
        decode::run(&data);
    }

    #[test]
    fn decode_mutated_golden(data in mutated_golden()) {
        decode::run(&data);
        auth::run(&data);
        client_link::run(&data);
    }

    #[test]
    fn auth_arbitrary(data in proptest::collection::vec(any::<u8>(), 0..600)) {
        auth::run(&data);
    }

    #[test]
    fn client_link_arbitrary(data in proptest::collection::vec(any::<u8>(), 0..1200)) {
        client_link::run(&data);
    }

    #[test]
    fn session_ops_arbitrary(data in proptest::collection::vec(any::<u8>(), 0..2000)) {
        session_ops::run(&data);
    }
}
