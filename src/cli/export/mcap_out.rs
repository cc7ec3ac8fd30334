//! A recording as one MCAP file: channels `/user1`, `/user2` and `/server`, each
//! with message encoding `json` and a `jsonschema` schema (Foxglove's convention for
//! JSON channels: the schema is a JSON Schema of `"type": "object"`, every message a
//! UTF-8 JSON object). One message per recorded row, log and publish time both the
//! row's `t_s` in ns (the run's nominal time from tick 0, not the wall clock: MCAP
//! readers show it as time since 1970-01-01). The manifest goes in as a Metadata
//! record named `manifest` (one key per top-level field, the value as compact JSON,
//! a string field unquoted), `check.json` as an attachment.
//!
//! Message shape: the per-axis columns of a CSV (`R_x`, `R_y`, `R_z`, ...,
//! `xj_tick_x`, ..., `F_x`, ...) become one object per stem with keys `x`, `y`,
//! `z` (`"R": {"x": 1.0, "y": 0.0, "z": 0.0}`), so that a plot path reads
//! `/user1.C.x`; the other columns keep their names. A tick of `-1` in the CSV (no
//! sample yet) is `null`; a non-finite float (JSON has none) would be `null` too.
//! No compression: the `mcap` crate is built without its zstd/lz4 features.

use super::table::{ns_from_s, Kind, Table, Values};
use anyhow::{Context, Result};
use serde_json::{json, Map, Value};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{Seek, Write};

/// One recorded table and where it goes.
pub struct Source<'a> {
    /// MCAP topic, e.g. `/user1`.
    pub topic: &'a str,
    /// Schema name, e.g. `hapticnet.UserRow`.
    pub schema_name: &'a str,
    /// The CSV file it came from (channel metadata `source`).
    pub file: &'a str,
    /// The rows.
    pub table: &'a Table,
}

/// The per-axis stem and axis of a column name (`R_x` → (`R`, `x`)), if it has one.
pub fn axis_split(name: &str) -> Option<(&str, &str)> {
    let (stem, axis) = name.rsplit_once('_')?;
    matches!(axis, "x" | "y" | "z").then_some((stem, axis))
}

/// What a column stem means and its unit, for the schema's descriptions.
fn describe(stem: &str) -> &'static str {
    match stem {
        "tick" => "tick number n",
        "t_s" => "nominal time n·T, s",
        "R" => "human force R, N",
        "X" => "device velocity X, m/s",
        "O" => "coupling input O, m/s",
        "Y" => "coupling force Y, N",
        "C" => "VE force applied over this tick, N",
        "F" => "force applied at the hand after watchdog and clamp, N",
        "xj_tick" => "remote tick whose velocity was used (null: none yet)",
        "c_tick" => "server tick whose VE force was applied (null: none yet)",
        "late_us" => "lateness of the tick's start against its deadline, µs",
        "flags" => "FLAG_* bits (docs/experiments.md)",
        "po_energy_j" => "passivity observer energy T·ΣC·X, J",
        "alpha_ns_per_m" => "TDPA passivity controller damper α, N·s/m (0: inactive)",
        "tdpa_w_j" => "TDPA observer E_in,remote − E_out,local after control, J",
        "wave_du" => "wave drift correction added to the forward wave applied, √W",
        "wave_dv" => "wave drift correction added to the return wave applied, √W",
        "Y1" => "user 1's coupling force used, N",
        "Y2" => "user 2's coupling force used, N",
        "V" => "VE integrator state V_1",
        "C1" => "VE force C_1 (C_2 = -C_1), N",
        "y1_tick" => "client tick of the Y_1 used (null: none yet)",
        "y2_tick" => "client tick of the Y_2 used (null: none yet)",
        "X1" => "user 1's velocity X_1 the server relayed to user 2, m/s",
        "X2" => "user 2's velocity X_2 the server relayed to user 1, m/s",
        "x1_tick" => "client tick of the X_1 relayed (null: nothing relayed)",
        "x2_tick" => "client tick of the X_2 relayed (null: nothing relayed)",
        _ => "",
    }
}

fn kind_schema(kind: Kind) -> Value {
    match kind {
        Kind::Tick | Kind::Flags => json!({"type": "integer", "minimum": 0}),
        Kind::OptTick => json!({"type": ["integer", "null"], "minimum": 0}),
        Kind::Float => json!({"type": ["number", "null"]}),
    }
}

/// The JSON Schema of a table's messages.
pub fn schema(title: &str, table: &Table) -> Value {
    let mut props = Map::new();
    for c in &table.columns {
        let kind = Kind::of(&c.name);
        match axis_split(&c.name) {
            Some((stem, axis)) => {
                let entry = props.entry(stem.to_string()).or_insert_with(
                    || json!({"type": "object", "description": describe(stem), "properties": {}}),
                );
                entry["properties"][axis] = kind_schema(kind);
            }
            None => {
                let mut s = kind_schema(kind);
                s["description"] = json!(describe(&c.name));
                props.insert(c.name.clone(), s);
            }
        }
    }
    let required: Vec<&String> = props.keys().collect();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": props,
        "required": required,
    })
}

fn cell(values: &Values, row: usize) -> Value {
    match values {
        Values::Tick(v) => json!(v[row]),
        Values::OptTick(v) => v[row].map_or(Value::Null, |t| json!(t)),
        Values::Flags(v) => json!(v[row]),
        // serde_json writes an f64 in its shortest round-trip form, so a reader
        // parses back the identical value; a non-finite one becomes null.
        Values::Float(v) => json!(v[row]),
    }
}

/// Row `row` of `table` as a JSON message object.
pub fn message(table: &Table, row: usize) -> Value {
    let mut obj = Map::new();
    for c in &table.columns {
        let v = cell(&c.values, row);
        match axis_split(&c.name) {
            Some((stem, axis)) => {
                obj.entry(stem.to_string())
                    .or_insert_with(|| Value::Object(Map::new()))[axis] = v;
            }
            None => {
                obj.insert(c.name.clone(), v);
            }
        }
    }
    Value::Object(obj)
}

/// The manifest as MCAP metadata: one key per top-level field; a string is stored
/// as itself, anything else as compact JSON.
pub fn manifest_metadata(manifest: &Value) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    if let Value::Object(o) = manifest {
        for (k, v) in o {
            let s = match v {
                Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            m.insert(k.clone(), s);
        }
    }
    m
}

/// What was written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// Messages per source, in the order given.
    pub messages: Vec<usize>,
    /// Whether the manifest went in as metadata.
    pub manifest: bool,
    /// Whether `check.json` went in as an attachment.
    pub check: bool,
}

/// Writes `sources` (plus the manifest and `check.json` text, when given) as one
/// MCAP stream. Messages of all channels are interleaved in log-time order (ties in
/// the order of `sources`), as MCAP readers replay them.
pub fn write<W: Write + Seek>(
    w: W,
    sources: &[Source<'_>],
    manifest: Option<&Value>,
    check_json: Option<&[u8]>,
) -> Result<Written> {
    let opts = mcap::WriteOptions::new()
        .compression(None)
        .profile("")
        .library(concat!("hapticnet ", env!("CARGO_PKG_VERSION")));
    let mut out = opts.create(w).context("starting the MCAP file")?;
    let mut channels = Vec::new();
    let mut order = Vec::new();
    let mut last_ns = 0u64;
    for (s_idx, s) in sources.iter().enumerate() {
        let schema_text = serde_json::to_vec(&schema(s.schema_name, s.table))?;
        let schema_id = out.add_schema(s.schema_name, "jsonschema", &schema_text)?;
        let meta = BTreeMap::from([("source".to_string(), s.file.to_string())]);
        channels.push(out.add_channel(schema_id, s.topic, "json", &meta)?);
        for (row, &t) in s.table.times_s()?.iter().enumerate() {
            let ns = ns_from_s(t).with_context(|| format!("{} row {}", s.file, row + 1))?;
            last_ns = last_ns.max(ns);
            order.push((ns, s_idx, row));
        }
    }
    order.sort_unstable();
    let mut messages = vec![0usize; sources.len()];
    for (ns, s_idx, row) in order {
        let data = serde_json::to_vec(&message(sources[s_idx].table, row))?;
        let header = mcap::records::MessageHeader {
            channel_id: channels[s_idx],
            sequence: u32::try_from(row).context("more than 2^32 rows")?,
            log_time: ns,
            publish_time: ns,
        };
        out.write_to_known_channel(&header, &data)?;
        messages[s_idx] += 1;
    }
    if let Some(m) = manifest {
        out.write_metadata(&mcap::records::Metadata {
            name: "manifest".to_string(),
            metadata: manifest_metadata(m),
        })?;
    }
    if let Some(c) = check_json {
        out.attach(&mcap::Attachment {
            log_time: last_ns,
            create_time: last_ns,
            name: "check.json".to_string(),
            media_type: "application/json".to_string(),
            data: Cow::Borrowed(c),
        })?;
    }
    out.finish().context("finishing the MCAP file")?;
    Ok(Written {
        messages,
        manifest: manifest.is_some(),
        check: check_json.is_some(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::export::table::Column;

    fn table() -> Table {
        Table {
            rows: 2,
            columns: vec![
                Column {
                    name: "tick".into(),
                    values: Values::Tick(vec![0, 1]),
                },
                Column {
                    name: "t_s".into(),
                    values: Values::Float(vec![0.0, 0.001]),
                },
                Column {
                    name: "C_x".into(),
                    values: Values::Float(vec![0.1 + 0.2, -1e-300]),
                },
                Column {
                    name: "C_y".into(),
                    values: Values::Float(vec![1.0, 2.0]),
                },
                Column {
                    name: "xj_tick_x".into(),
                    values: Values::OptTick(vec![None, Some(0)]),
                },
                Column {
                    name: "late_us".into(),
                    values: Values::Float(vec![3.5, 0.0]),
                },
            ],
        }
    }

    #[test]
    fn per_axis_columns_nest_and_others_keep_their_names() {
        assert_eq!(axis_split("xj_tick_x"), Some(("xj_tick", "x")));
        assert_eq!(axis_split("late_us"), None);
        assert_eq!(axis_split("po_energy_j"), None);
        let m = message(&table(), 0);
        assert_eq!(m["C"]["x"].as_f64(), Some(0.1 + 0.2));
        assert_eq!(m["xj_tick"]["x"], Value::Null);
        assert_eq!(m["late_us"].as_f64(), Some(3.5));
        let m = message(&table(), 1);
        assert_eq!(m["C"]["x"].as_f64(), Some(-1e-300));
        assert_eq!(m["xj_tick"]["x"].as_u64(), Some(0));
        let s = schema("t", &table());
        assert_eq!(s["type"], "object");
        assert_eq!(s["properties"]["C"]["type"], "object");
        assert_eq!(s["properties"]["tick"]["type"], "integer");
    }

    #[test]
    fn string_manifest_fields_are_unquoted_and_others_are_json() {
        let m = manifest_metadata(&json!({"mode": "lockstep", "duration_ticks": 5, "seed": null}));
        assert_eq!(m["mode"], "lockstep");
        assert_eq!(m["duration_ticks"], "5");
        assert_eq!(m["seed"], "null");
    }
}
