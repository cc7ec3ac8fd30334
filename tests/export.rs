//! `hapticnet export`: MCAP and Parquet read back through the crates' own readers
//! (and Python's pyarrow / mcap where installed) hold every value of the CSVs, with
//! the same row counts; a missing directory and a truncated CSV are clear errors.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hapticnet"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hapticnet-export-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// `hapticnet export DIR --format FORMAT [--out OUT]`, which must succeed; its stdout.
fn export(dir: &Path, format: &str, out: Option<&Path>) -> String {
    let mut c = bin();
    c.arg("export").arg(dir).args(["--format", format]);
    if let Some(o) = out {
        c.arg("--out").arg(o);
    }
    ok(c.output().unwrap())
}

/// An offline run with jitter (remote-velocity ages vary, held-sample flags are
/// set, the first ticks have no sample: `-1`), plus a manifest and a check.json.
fn simulated_run(name: &str) -> PathBuf {
    let dir = scratch(name);
    ok(bin()
        .args([
            "simulate", "--k", "10", "--ke", "1", "--be", "17", "--delay", "2", "--period", "0.01",
        ])
        .args(["--tick-jitter", "uniform:3", "--ticks", "1500", "--out"])
        .arg(&dir)
        .output()
        .unwrap());
    fs::write(
        dir.join("manifest.json"),
        r#"{"mode": "lockstep", "duration_ticks": 1500, "config": {"ve": {"k": 10.0}}}"#,
    )
    .unwrap();
    fs::write(dir.join("check.json"), r#"{"agree": true, "note": "test"}"#).unwrap();
    dir
}

/// A CSV as its header and its rows of raw fields.
fn csv_fields(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut rd = csv::Reader::from_path(path).unwrap();
    let header = rd.headers().unwrap().iter().map(str::to_string).collect();
    let rows = rd
        .records()
        .map(|r| r.unwrap().iter().map(str::to_string).collect())
        .collect();
    (header, rows)
}

/// How one exported value compares with its CSV field: equal means the same
/// `f64` bits, the same integer, or null for `-1`.
fn same(field: &str, got: &Exported) -> bool {
    match got {
        Exported::Null => field == "-1",
        Exported::Int(i) => field.parse::<i128>().ok() == Some(*i),
        Exported::Float(f) => field.parse::<f64>().map(f64::to_bits).ok() == Some(f.to_bits()),
    }
}

/// A value as a reader gave it back.
#[derive(Debug, Clone, Copy)]
enum Exported {
    Null,
    Int(i128),
    Float(f64),
}

/// Counts (values compared, values differing) between a CSV and exported rows
/// given as column name → value maps.
fn compare(csv: &Path, rows: &[HashMap<String, Exported>]) -> (usize, usize) {
    let (header, fields) = csv_fields(csv);
    assert_eq!(fields.len(), rows.len(), "row count of {}", csv.display());
    let (mut n, mut bad) = (0, 0);
    for (f, r) in fields.iter().zip(rows) {
        for (name, field) in header.iter().zip(f) {
            n += 1;
            match r.get(name) {
                Some(v) if same(field, v) => {}
                _ => bad += 1,
            }
        }
    }
    (n, bad)
}

/// A JSON scalar's text as a value: Rust's own float parsing, which is correctly
/// rounded (serde_json's default float parsing is not: without its
/// `float_roundtrip` feature it can be 1 ULP off, which would hide or fake a
/// difference).
fn scalar(text: &str) -> Exported {
    let t = text.trim();
    if t == "null" {
        Exported::Null
    } else if let Ok(i) = t.parse::<i128>() {
        Exported::Int(i)
    } else {
        Exported::Float(
            t.parse::<f64>()
                .unwrap_or_else(|_| panic!("not a number: {t}")),
        )
    }
}

/// Flattens one message of the export's shape (an object whose values are scalars
/// or objects of scalars, no strings) to CSV column names: `{"C": {"x": 1.0}}` → `C_x`.
fn flatten(text: &str) -> HashMap<String, Exported> {
    let mut out = HashMap::new();
    let body = text
        .trim()
        .strip_prefix('{')
        .and_then(|b| b.strip_suffix('}'))
        .unwrap();
    let mut rest = body;
    while !rest.is_empty() {
        let (key, after) = rest.trim_start_matches(',').split_once(':').unwrap();
        let key = key.trim().trim_matches('"').to_string();
        if let Some(inner) = after.strip_prefix('{') {
            let (obj, tail) = inner.split_once('}').unwrap();
            for kv in obj.split(',') {
                let (axis, v) = kv.split_once(':').unwrap();
                out.insert(
                    format!("{key}_{}", axis.trim().trim_matches('"')),
                    scalar(v),
                );
            }
            rest = tail;
        } else {
            let end = after.find(',').unwrap_or(after.len());
            out.insert(key, scalar(&after[..end]));
            rest = &after[end..];
        }
    }
    out
}

/// Each topic's messages: (log time ns, row as column name → value).
type Topics = HashMap<String, Vec<(u64, HashMap<String, Exported>)>>;

/// The MCAP messages of each topic, flattened back to CSV column names
/// (`{"C": {"x": ..}}` → `C_x`), with their log times.
fn mcap_rows(bytes: &[u8]) -> Topics {
    let mut by_topic = Topics::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "json");
        let s = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(s.encoding, "jsonschema");
        // Still valid JSON, whatever the flattening below assumes.
        let obj: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        assert!(obj.is_object());
        let row = flatten(std::str::from_utf8(&m.data).unwrap());
        by_topic
            .entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, row));
    }
    by_topic
}

#[test]
fn mcap_holds_every_csv_value_the_manifest_and_check_json() {
    let dir = simulated_run("mcap");
    let out = dir.join("exported.mcap");
    let text = export(&dir, "mcap", Some(&out));
    assert!(text.contains("check.json attached"), "{text}");
    let bytes = fs::read(&out).unwrap();
    let topics = mcap_rows(&bytes);
    assert_eq!(topics.len(), 3);
    let mut total = 0;
    for (topic, file) in [
        ("/user1", "user1.csv"),
        ("/user2", "user2.csv"),
        ("/server", "server.csv"),
    ] {
        let msgs = &topics[topic];
        // Log time is t_s in ns; rows arrive in tick order.
        for (i, (ns, row)) in msgs.iter().enumerate() {
            let Exported::Float(t) = row["t_s"] else {
                panic!("t_s")
            };
            assert_eq!(*ns, (t * 1e9).round() as u64);
            assert!(matches!(row["tick"], Exported::Int(n) if n == i as i128));
        }
        let rows: Vec<_> = msgs.iter().map(|(_, r)| r.clone()).collect();
        let (n, bad) = compare(&dir.join(file), &rows);
        assert_eq!(bad, 0, "{topic}: {bad} of {n} values differ");
        assert_eq!(rows.len(), 1500);
        total += n;
    }
    // x only: 17 user and 13 server columns (an all-axes run has 37 and 33).
    assert_eq!(total, 1500 * (17 + 17 + 13));
    // The run has both kinds of tick cell: a missing sample (null) and a real one.
    let u1 = &topics["/user1"];
    assert!(matches!(u1[0].1["xj_tick_x"], Exported::Null));
    assert!(matches!(u1[1499].1["xj_tick_x"], Exported::Int(_)));

    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.name, "manifest");
    assert_eq!(meta.metadata["mode"], "lockstep");
    assert_eq!(meta.metadata["duration_ticks"], "1500");
    assert_eq!(meta.metadata["config"], r#"{"ve":{"k":10.0}}"#);
    assert_eq!(summary.attachment_indexes.len(), 1);
    let att = mcap::read::attachment(&bytes, &summary.attachment_indexes[0]).unwrap();
    assert_eq!(att.name, "check.json");
    assert_eq!(att.media_type, "application/json");
    assert_eq!(
        &att.data[..],
        fs::read(dir.join("check.json")).unwrap().as_slice()
    );
    fs::remove_dir_all(&dir).ok();
}

fn parquet_rows(path: &Path) -> (Vec<HashMap<String, Exported>>, HashMap<String, String>) {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let reader = SerializedFileReader::new(fs::File::open(path).unwrap()).unwrap();
    let kv = reader
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .map(|e| (e.key.clone(), e.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default();
    let mut rows = Vec::new();
    for row in reader.get_row_iter(None).unwrap() {
        let row = row.unwrap();
        let mut r = HashMap::new();
        for (name, field) in row.get_column_iter() {
            let v = match field {
                Field::Null => Exported::Null,
                Field::ULong(u) => Exported::Int(*u as i128),
                Field::UInt(u) => Exported::Int(*u as i128),
                Field::Double(f) => Exported::Float(*f),
                other => panic!("{name}: unexpected parquet type {other:?}"),
            };
            r.insert(name.clone(), v);
        }
        rows.push(r);
    }
    (rows, kv)
}

#[test]
fn parquet_holds_every_csv_value_in_typed_columns() {
    let dir = simulated_run("parquet");
    let out = dir.join("pq");
    export(&dir, "parquet", Some(&out));
    let manifest = fs::read_to_string(dir.join("manifest.json")).unwrap();
    for stem in ["user1", "user2", "server"] {
        let (rows, kv) = parquet_rows(&out.join(format!("{stem}.parquet")));
        assert_eq!(rows.len(), 1500);
        let (n, bad) = compare(&dir.join(format!("{stem}.csv")), &rows);
        assert_eq!(bad, 0, "{stem}: {bad} of {n} values differ");
        assert_eq!(kv["hapticnet.source"], format!("{stem}.csv"));
        assert_eq!(kv["hapticnet.manifest"], manifest);
    }

    // The comparison can say no: one changed CSV value is one difference.
    let (rows, _) = parquet_rows(&out.join("user1.parquet"));
    let text = fs::read_to_string(dir.join("user1.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut f: Vec<String> = lines[100].split(',').map(str::to_string).collect();
    f[3] = format!("{:?}", f[3].parse::<f64>().unwrap() + 1e-9); // X_x
    lines[100] = f.join(",");
    let changed = dir.join("changed.csv");
    fs::write(&changed, lines.join("\n") + "\n").unwrap();
    assert_eq!(compare(&changed, &rows).1, 1);
    fs::remove_dir_all(&dir).ok();
}

/// A `server.csv` from before the relayed-velocity columns (the last four, `X1_x`,
/// `X2_x`, `x1_tick_x`, `x2_tick_x`) still exports, with the columns it has and every
/// value of them; the current one exports those columns too.
#[test]
fn an_older_server_csv_without_the_relay_columns_exports() {
    let dir = simulated_run("old-server");
    let text = fs::read_to_string(dir.join("server.csv")).unwrap();
    assert!(text
        .lines()
        .next()
        .unwrap()
        .ends_with(",flags,X1_x,X2_x,x1_tick_x,x2_tick_x"));
    let old: String = text
        .lines()
        .map(|l| l.split(',').take(9).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    fs::write(dir.join("server.csv"), &old).unwrap();
    let out = dir.join("pq");
    export(&dir, "parquet", Some(&out));
    let (rows, _) = parquet_rows(&out.join("server.parquet"));
    assert_eq!(rows.len(), 1500);
    assert_eq!(rows[0].len(), 9, "{:?}", rows[0].keys());
    assert!(!rows[0].contains_key("X1_x"));
    let (n, bad) = compare(&dir.join("server.csv"), &rows);
    assert_eq!((n, bad), (1500 * 9, 0));
    fs::remove_dir_all(&dir).ok();
}

/// Python's readers, where installed: pyarrow for Parquet, the `mcap` package for
/// MCAP. Without them the test says so on stdout and passes (they are optional).
#[test]
fn python_readers_agree_where_installed() {
    let probe = Command::new("python3")
        .args(["-c", "import pyarrow.parquet, mcap.reader"])
        .output();
    if !matches!(&probe, Ok(o) if o.status.success()) {
        println!("SKIPPED python_readers_agree_where_installed: python3 with pyarrow and mcap not installed");
        return;
    }
    let dir = simulated_run("python");
    export(&dir, "parquet", None);
    export(&dir, "mcap", None);
    let script = r#"
import csv, json, sys
import pyarrow.parquet as pq
from mcap.reader import make_reader
d = sys.argv[1]
def cell(s):
    return None if s == "-1" else (int(s) if s.lstrip("-").isdigit() else float(s))
bad = n = 0
csvs = {}
for stem in ["user1", "user2", "server"]:
    rows = list(csv.DictReader(open(f"{d}/{stem}.csv")))
    csvs[stem] = rows
    t = pq.read_table(f"{d}/{stem}.parquet").to_pylist()
    assert len(t) == len(rows), (stem, len(t), len(rows))
    for r, p in zip(rows, t):
        for k, v in r.items():
            n += 1
            bad += cell(v) != p[k]
seen = {s: 0 for s in csvs}
with open(f"{d}/run.mcap", "rb") as f:
    for schema, channel, msg in make_reader(f).iter_messages():
        stem = channel.topic.lstrip("/")
        row = csvs[stem][seen[stem]]
        seen[stem] += 1
        obj = json.loads(msg.data)
        for k, v in row.items():
            n += 1
            stem_, _, axis = k.rpartition("_")
            got = obj[stem_][axis] if axis in ("x", "y", "z") else obj[k]
            bad += cell(v) != got
assert all(seen[s] == len(csvs[s]) for s in csvs), seen
print(f"python: {n} values compared, {bad} differ")
sys.exit(1 if bad else 0)
"#;
    let out = Command::new("python3")
        .args(["-c", script])
        .arg(&dir)
        .output()
        .unwrap();
    let text = ok(out);
    println!("{text}");
    assert!(text.contains(", 0 differ"), "{text}");
    fs::remove_dir_all(&dir).ok();
}

/// The reader Foxglove Studio and Lichtblick open local MCAP files with, `@mcap/core`
/// (`McapIndexedReader`), under Node: `tests/js/mcap_foxglove.mjs` reads the summary
/// and chunk indexes, checks every message against its channel's JSON schema and
/// compares every value with the CSVs; a changed CSV value must be caught. Where Node
/// or the module is missing (`.ci/run` installs it into `target/mcap-js`, or set
/// `HNET_MCAP_JS` to a directory holding `node_modules/@mcap/core`) the test says
/// SKIPPED on stdout, and fails when `CI` is set.
#[test]
fn foxglove_reader_opens_the_file_where_installed() {
    let prefix = std::env::var_os("HNET_MCAP_JS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target/mcap-js"));
    let node_ok = Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !node_ok || !prefix.join("node_modules/@mcap/core/package.json").exists() {
        let why = format!(
            "SKIPPED foxglove_reader_opens_the_file_where_installed: node or @mcap/core not in {}",
            prefix.display()
        );
        println!("{why}");
        assert!(std::env::var_os("CI").is_none(), "{why} (CI is set)");
        return;
    }
    // The script resolves @mcap/core from its own directory.
    let script = prefix.join("mcap_foxglove.mjs");
    fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/js/mcap_foxglove.mjs"),
        &script,
    )
    .unwrap();
    let dir = simulated_run("foxglove");
    export(&dir, "mcap", None);
    let run = || {
        Command::new("node")
            .arg(&script)
            .arg(&dir)
            .output()
            .unwrap()
    };
    let text = ok(run());
    println!("{text}");
    let r: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(r["differ"], 0, "{text}");
    assert_eq!(r["off_schema"], 0, "{text}");
    assert_eq!(r["channels"]["/user1"], 1500, "{text}");
    assert_eq!(r["channels"]["/server"], 1500, "{text}");
    assert!(r["values"].as_u64().unwrap() > 3 * 1500 * 9, "{text}");
    assert_eq!(r["metadata"], serde_json::json!(["manifest"]));
    assert_eq!(r["attachments"], serde_json::json!(["check.json"]));
    // A changed value in the CSV is a difference the reader must report.
    let csv = dir.join("user1.csv");
    let mut lines: Vec<String> = fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    let mut f: Vec<String> = lines[200].split(',').map(String::from).collect();
    f[3] = format!("{:?}", f[3].parse::<f64>().unwrap() + 1e-9);
    lines[200] = f.join(",");
    fs::write(&csv, lines.join("\n") + "\n").unwrap();
    let out = run();
    assert!(!out.status.success(), "a changed value went unnoticed");
    assert!(String::from_utf8_lossy(&out.stdout).contains("\"differ\":1"));
    fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_missing_directory_and_a_truncated_csv_are_clear_errors() {
    let out = bin()
        .args(["export", "/nonexistent/hapticnet-run", "--format", "mcap"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not a run directory"), "{err}");

    let dir = simulated_run("truncated");
    let p = dir.join("user2.csv");
    let mut bytes = fs::read(&p).unwrap();
    bytes.truncate(bytes.len() - 7);
    fs::write(&p, bytes).unwrap();
    for format in ["mcap", "parquet"] {
        let out = bin()
            .arg("export")
            .arg(&dir)
            .args(["--format", format])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{format}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("user2.csv") && err.contains("truncated"),
            "{err}"
        );
    }
    // Nothing half-written is left behind.
    assert!(!dir.join("run.mcap").exists());
    assert!(!dir.join("user1.parquet").exists());

    let dir2 = simulated_run("missing");
    fs::remove_file(dir2.join("server.csv")).unwrap();
    let out = bin()
        .arg("export")
        .arg(&dir2)
        .args(["--format", "parquet"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("server.csv"));
    fs::remove_dir_all(&dir).ok();
    fs::remove_dir_all(&dir2).ok();
}

/// `run --export mcap` writes run.mcap next to the CSVs of a real (lockstep) run.
#[test]
fn run_export_writes_next_to_the_csvs() {
    let dir = scratch("run").join("r");
    let out = bin()
        .args([
            "run",
            "--mode",
            "lockstep",
            "--duration",
            "0.3",
            "--export",
            "mcap",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("mcap: "),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = fs::read(dir.join("run.mcap")).unwrap();
    let topics = mcap_rows(&bytes);
    for (topic, file) in [("/user1", "user1.csv"), ("/server", "server.csv")] {
        let rows: Vec<_> = topics[topic].iter().map(|(_, r)| r.clone()).collect();
        assert_eq!(compare(&dir.join(file), &rows).1, 0);
    }
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.attachment_indexes.len(), 1, "check.json attached");
    assert_eq!(summary.metadata_indexes.len(), 1, "manifest as metadata");
    fs::remove_dir_all(dir.parent().unwrap()).ok();
}
