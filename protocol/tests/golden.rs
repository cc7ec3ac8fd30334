//! Golden vectors: `tests/golden/<kind>.hex` holds the bytes of the sample packet of each
//! kind (`common::sample`), and `docs/wire.md` shows the same hex after a
//! `<!-- golden:<kind> -->` marker. These tests check encoder, decoder, files and
//! document against each other, so none of them can drift.
//!
//! After an intended wire change, regenerate files and document with
//! `HNET_BLESS=1 cargo test -p protocol --test golden` and review the diff.

mod common;

use common::*;
use protocol::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const HASH_NAME: &str = "config_hash";

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn wire_md() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/wire.md")
}

/// With `HNET_BLESS` set, rewrites the golden files and the document's blocks, once
/// per test run, before any test reads them.
fn bless_if_asked() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    if std::env::var_os("HNET_BLESS").is_some() {
        ONCE.call_once(|| bless(&expected()));
    }
}

/// The expected content of every golden block, by name.
fn expected() -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    for kind in MessageKind::ALL {
        m.insert(
            kind.name().to_string(),
            to_hex(&encode(&sample(kind)).unwrap()),
        );
    }
    for (name, bytes) in auth_vectors() {
        m.insert(name.to_string(), to_hex(&bytes));
    }
    m.insert(
        HASH_NAME.to_string(),
        format!("{:#018x}\n", config_hash(&sample_config())),
    );
    m
}

/// The authentication sample: secret, nonces, session 1, slot 1.
const AUTH_SECRET: &[u8] = b"correct horse battery staple";
const NONCE_C: [u8; 16] = [
    0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0a, 0x0b, 0x0c, 0x0d, 0x0e, 0x0f,
];
const NONCE_S: [u8; 16] = [
    0x10, 0x11, 0x12, 0x13, 0x14, 0x15, 0x16, 0x17, 0x18, 0x19, 0x1a, 0x1b, 0x1c, 0x1d, 0x1e, 0x1f,
];

/// Golden vectors of `docs/wire.md` "Authentication": the three keys (K_hs, K_up,
/// K_down, 32 bytes each), and the sealed Join (token = client nonce), Welcome and
/// Uplink of the samples.
fn auth_vectors() -> Vec<(&'static str, Vec<u8>)> {
    use protocol::auth::*;
    let secret = Secret::new(AUTH_SECRET.to_vec()).unwrap();
    let (up, down) = secret.session_key_bytes(&NONCE_C, &NONCE_S, 1, Slot::One);
    let mut keys = secret.handshake_key_bytes().to_vec();
    keys.extend_from_slice(&up);
    keys.extend_from_slice(&down);
    let hs = secret.handshake_key();
    let k = secret.session_keys(&NONCE_C, &NONCE_S, 1, Slot::One);
    let sealed = |p: &Packet, f: &dyn Fn(&mut [u8], usize) -> usize| {
        let mut buf = vec![0u8; MAX_PACKET_LEN + 32];
        let n = encode_into(p, &mut buf).unwrap();
        let n = f(&mut buf, n);
        buf.truncate(n);
        buf
    };
    let mut join = sample(MessageKind::Join);
    if let Message::Join(j) = &mut join.message {
        j.token = NONCE_C.to_vec();
    }
    vec![
        ("auth_keys", keys),
        ("auth_join", sealed(&join, &|b, n| seal(&hs, b, n).unwrap())),
        (
            "auth_welcome",
            sealed(&sample(MessageKind::Welcome), &|b, n| {
                seal_with(&hs, b, n, &NONCE_S, &NONCE_C).unwrap()
            }),
        ),
        (
            "auth_uplink",
            sealed(&sample(MessageKind::Uplink), &|b, n| {
                seal(&k.up, b, n).unwrap()
            }),
        ),
    ]
}

fn file_for(name: &str) -> PathBuf {
    let ext = if name == HASH_NAME { "txt" } else { "hex" };
    golden_dir().join(format!("{name}.{ext}"))
}

/// Golden blocks of the document: `<!-- golden:NAME -->`, then the next fenced block.
/// Returns name → (block content, byte range of the content in the document).
fn doc_blocks(doc: &str) -> BTreeMap<String, (String, std::ops::Range<usize>)> {
    const MARK: &str = "<!-- golden:";
    let mut out = BTreeMap::new();
    let mut pos = 0;
    while let Some(i) = doc[pos..].find(MARK) {
        let start = pos + i + MARK.len();
        let end = start
            + doc[start..]
                .find("-->")
                .expect("unterminated golden marker");
        let name = doc[start..end].trim().to_string();
        let fence = end
            + doc[end..]
                .find("```")
                .expect("golden marker without a block");
        let body = fence + doc[fence..].find('\n').expect("fence line") + 1;
        let close = body + doc[body..].find("```").expect("unterminated block");
        let prev = out.insert(name.clone(), (doc[body..close].to_string(), body..close));
        assert!(
            prev.is_none(),
            "golden block {name} appears twice in docs/wire.md"
        );
        pos = close + 3;
    }
    out
}

fn normalize(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn bless(expected: &BTreeMap<String, String>) {
    std::fs::create_dir_all(golden_dir()).unwrap();
    for (name, text) in expected {
        std::fs::write(file_for(name), text).unwrap();
    }
    let mut doc = std::fs::read_to_string(wire_md()).unwrap();
    let mut blocks: Vec<_> = doc_blocks(&doc).into_iter().collect();
    blocks.sort_by_key(|(_, (_, r))| std::cmp::Reverse(r.start));
    for (name, (_, range)) in blocks {
        if let Some(text) = expected.get(&name) {
            doc.replace_range(range, text);
        }
    }
    std::fs::write(wire_md(), doc).unwrap();
}

#[test]
fn golden_files_match_the_encoder() {
    bless_if_asked();
    let expected = expected();
    for (name, text) in &expected {
        let path = file_for(name);
        let file = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (run with HNET_BLESS=1)", path.display()));
        assert_eq!(normalize(&file), normalize(text), "{}", path.display());
    }
    // No stray golden files.
    for entry in std::fs::read_dir(golden_dir()).unwrap() {
        let stem = entry.unwrap().path();
        let stem = stem.file_stem().unwrap().to_str().unwrap().to_string();
        assert!(expected.contains_key(&stem), "stray golden file {stem}");
    }
}

#[test]
fn golden_files_decode_to_the_samples() {
    bless_if_asked();
    for kind in MessageKind::ALL {
        let text = std::fs::read_to_string(file_for(kind.name())).unwrap();
        let bytes = from_hex(&text);
        assert_eq!(decode(&bytes), Ok(sample(kind)), "{}", kind.name());
        assert_eq!(bytes[6], kind.code());
        if let Some(n) = kind.fixed_len() {
            assert_eq!(bytes.len(), n, "{}", kind.name());
        }
    }
}

#[test]
fn wire_md_shows_the_golden_vectors() {
    bless_if_asked();
    let expected = expected();
    let doc = std::fs::read_to_string(wire_md()).unwrap();
    let blocks = doc_blocks(&doc);
    let names: Vec<_> = blocks.keys().cloned().collect();
    let want: Vec<_> = expected.keys().cloned().collect();
    assert_eq!(names, want, "golden blocks in docs/wire.md");
    for (name, (text, _)) in &blocks {
        let file = std::fs::read_to_string(file_for(name)).unwrap();
        assert_eq!(
            normalize(text),
            normalize(&file),
            "docs/wire.md block {name} differs from {}",
            file_for(name).display()
        );
    }
    // The Python example under "Uplink" hard-codes the sample hash.
    let example = format!("config_hash = {:#018x}", config_hash(&sample_config()));
    assert!(
        doc.contains(&example),
        "docs/wire.md should contain `{example}`"
    );
}

#[test]
fn golden_config_hash_is_fnv_of_the_welcome_config_bytes() {
    bless_if_asked();
    let welcome = from_hex(&std::fs::read_to_string(file_for("welcome")).unwrap());
    // The config starts after the header and the slot byte and runs to the end.
    let config_bytes = &welcome[HEADER_LEN + 1..];
    let text = std::fs::read_to_string(file_for(HASH_NAME)).unwrap();
    let hash = u64::from_str_radix(text.trim().trim_start_matches("0x"), 16).unwrap();
    assert_eq!(fnv1a64(config_bytes), hash);
    assert_eq!(config_hash(&sample_config()), hash);
    // Every sample after the Join carries it in header bytes 32..40.
    assert_eq!(&welcome[32..40], &hash.to_le_bytes());
}

#[test]
fn golden_auth_vectors_open_with_the_documented_keys() {
    bless_if_asked();
    use protocol::auth::*;
    let read = |n: &str| from_hex(&std::fs::read_to_string(file_for(n)).unwrap());
    let keys = read("auth_keys");
    let hs = MacKey::new(keys[..32].try_into().unwrap());
    let up = MacKey::new(keys[32..64].try_into().unwrap());
    let join = read("auth_join");
    let p = decode(open(&hs, &join).unwrap()).unwrap();
    assert!(matches!(&p.message, Message::Join(j) if j.token == NONCE_C));
    let welcome = read("auth_welcome");
    let (p, ns) = open_with(&hs, &welcome, NONCE_LEN, &NONCE_C).unwrap();
    assert_eq!(ns, NONCE_S);
    assert_eq!(decode(p), Ok(sample(MessageKind::Welcome)));
    let uplink = read("auth_uplink");
    assert_eq!(
        decode(open(&up, &uplink).unwrap()),
        Ok(sample(MessageKind::Uplink))
    );
    assert_eq!(open(&hs, &uplink), Err(AuthError::BadTag));
}
