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
    m.insert(
        HASH_NAME.to_string(),
        format!("{:#018x}\n", config_hash(&sample_config())),
    );
    m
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
