//! The byte tables of `docs/wire.md` against the encoder: every `| offset | size | …`
//! table is parsed, its rows must chain (each row starts where the one before ends),
//! its end must equal the size its heading states, and, for a packet kind, the
//! encoded golden sample's length. The config-hash range the prose states is checked
//! against the sample Welcome's bytes. (A client written from the doc alone trusted
//! "through the second profile" and refused every Welcome: the jitter spec is covered
//! too; this test reads the range out of the doc, so that slip cannot come back.)

mod common;

use common::*;
use protocol::*;

/// `a + b·V` for the one length variable a table uses (P, L or T).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Lin {
    a: i64,
    b: i64,
}

/// Parses `40`, `215+P`, `8 + P`, `49+L`, `L`, `P`, `T`.
fn lin(s: &str) -> Option<Lin> {
    let s: String = s.chars().filter(|c| !c.is_whitespace()).collect();
    let mut out = Lin { a: 0, b: 0 };
    for term in s.split('+') {
        match term {
            "P" | "L" | "T" => out.b += 1,
            n => out.a += n.parse::<i64>().ok()?,
        }
    }
    Some(out)
}

struct Table {
    /// The `##`/`###` heading above the table.
    heading: String,
    /// (offset, size, field) per row.
    rows: Vec<(Lin, Lin, String)>,
}

fn tables(doc: &str) -> Vec<Table> {
    let mut out = Vec::new();
    let mut heading = String::new();
    let mut cur: Option<Table> = None;
    for line in doc.lines() {
        if line.starts_with('#') {
            heading = line.trim_start_matches('#').trim().to_string();
        }
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() > 3 && cells[1] == "offset" && cells[2] == "size" {
            cur = Some(Table {
                heading: heading.clone(),
                rows: Vec::new(),
            });
            continue;
        }
        if let Some(t) = cur.as_mut() {
            if !line.starts_with('|') {
                out.push(cur.take().unwrap());
                continue;
            }
            if cells[1].starts_with("---") {
                continue;
            }
            let (Some(o), Some(z)) = (lin(cells[1]), lin(cells[2])) else {
                panic!("{}: row `{line}` has no offset/size", t.heading);
            };
            t.rows.push((o, z, cells[4].to_string()));
        }
    }
    out.extend(cur);
    out
}

/// The size a heading states: `Header (40 bytes, …)`, `Start (`0x03`, 57 bytes)`,
/// `SessionConfig (215 + P bytes)`.
fn stated_size(heading: &str) -> Option<Lin> {
    let inner = heading.split('(').nth(1)?.split(')').next()?;
    let part = inner
        .split(',')
        .map(str::trim)
        .find(|p| p.ends_with("bytes"))?;
    lin(part.trim_end_matches("bytes"))
}

fn doc() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/wire.md")).unwrap()
}

#[test]
fn every_table_chains_and_ends_at_its_stated_size() {
    let doc = doc();
    let ts = tables(&doc);
    assert!(ts.len() >= 10, "only {} byte tables found", ts.len());
    for t in &ts {
        for w in t.rows.windows(2) {
            let ((o0, z0, f0), (o1, _, f1)) = (&w[0], &w[1]);
            let end = Lin {
                a: o0.a + z0.a,
                b: o0.b + z0.b,
            };
            assert_eq!(
                end, *o1,
                "{}: {f0} ends at {end:?}, {f1} starts at {o1:?}",
                t.heading
            );
        }
        let (o, z, _) = t.rows.last().unwrap();
        let end = Lin {
            a: o.a + z.a,
            b: o.b + z.b,
        };
        if let Some(size) = stated_size(&t.heading) {
            assert_eq!(end, size, "{}: rows end at {end:?}", t.heading);
        }
    }
}

/// Where a packet kind's table ends, evaluated at the sample's variable length.
#[test]
fn each_kind_table_ends_at_the_encoded_sample_length() {
    let doc = doc();
    let ts = tables(&doc);
    for kind in MessageKind::ALL {
        let p = sample(kind);
        let len = encode(&p).unwrap().len() as i64;
        let var = match &p.message {
            Message::Join(j) => j.token.len(),
            Message::Welcome(w) => w.config.plant.len(),
            Message::Leave(l) => l.text.len(),
            Message::Reject(r) => r.text.len(),
            _ => 0,
        } as i64;
        let title = match kind {
            MessageKind::Leave | MessageKind::Reject => "Leave (".to_string(),
            _ => format!("{} (", kind_title(kind)),
        };
        let end = if kind == MessageKind::Heartbeat {
            // The header alone: the Header table.
            let t = ts
                .iter()
                .find(|t| t.heading.starts_with("Header ("))
                .unwrap();
            let (o, z, _) = t.rows.last().unwrap();
            o.a + z.a
        } else {
            let t = ts
                .iter()
                .find(|t| t.heading.starts_with(&title))
                .unwrap_or_else(|| panic!("no table for {kind:?}"));
            let (o, z, _) = t.rows.last().unwrap();
            o.a + z.a + (o.b + z.b) * var
        };
        assert_eq!(
            end, len,
            "{kind:?}: the doc's table ends at {end}, the encoder writes {len}"
        );
    }
}

fn kind_title(kind: MessageKind) -> &'static str {
    match kind {
        MessageKind::Join => "Join",
        MessageKind::Welcome => "Welcome",
        MessageKind::Start => "Start",
        MessageKind::Leave => "Leave",
        MessageKind::Heartbeat => "Heartbeat",
        MessageKind::Reject => "Reject",
        MessageKind::Retry => "Retry",
        MessageKind::Uplink => "Uplink",
        MessageKind::Downlink => "Downlink",
    }
}

/// The prose's config-hash range ("Welcome bytes 41 through 255 + P"), read from the
/// doc, hashed over the sample Welcome, equals the sample's config hash; one byte
/// fewer (the range a reader of "through the second profile" would take) does not.
#[test]
fn the_documented_hash_range_reproduces_the_welcome_hash() {
    let doc = doc();
    let sec = doc
        .split("## Config hash")
        .nth(1)
        .expect("a Config hash section");
    let at = sec.find("Welcome bytes ").expect("the range in the prose") + "Welcome bytes ".len();
    let rest = &sec[at..];
    let (first, rest) = rest.split_once(" through ").expect("`A through B`");
    let last = rest.split(',').next().unwrap();
    let first = lin(first).unwrap();
    let last = lin(last).unwrap();
    let w = encode(&sample(MessageKind::Welcome)).unwrap();
    let p = sample_config().plant.len() as i64;
    let (a, b) = (
        (first.a + first.b * p) as usize,
        (last.a + last.b * p) as usize,
    );
    assert_eq!(
        b + 1,
        w.len(),
        "the range should end at the Welcome's last byte"
    );
    let want = config_hash(&sample_config());
    assert_eq!(fnv1a64(&w[a..=b]), want);
    // The second profile ends 25 bytes earlier: that range does not give the hash.
    assert_ne!(fnv1a64(&w[a..=b - 25]), want);
    assert_eq!(&w[32..40], &want.to_le_bytes());
}
