//! A recorded table as one Parquet file, written with the `parquet` crate's
//! low-level column writer (no arrow: the crate is built without default features,
//! which keeps arrow's ten crates out of the build; see README's design notes).
//!
//! One file per recording (`user1.parquet`, `user2.parquet`, `server.parquet`), not
//! one file with a `source` column: the user and server tables have different
//! columns (29 against 21), so one file would carry null-filled columns on every
//! row and a reader would have to filter by source before any column meant
//! anything. Per recording, every column is typed and (but for the ticks of samples
//! not yet received) required, and `read_parquet("user1.parquet")` gives the same
//! frame as `read_csv("user1.csv")`.
//!
//! Types: `tick` UINT64 (INT64 with an unsigned logical type), the `*_tick_*`
//! columns optional UINT64 (the CSV's `-1`, no sample yet, is null), `flags` UINT32,
//! every other column DOUBLE, named as in the CSV. The manifest's JSON text is in
//! the footer's key-value metadata as `hapticnet.manifest`, the CSV's name as
//! `hapticnet.source`. Uncompressed; row groups of at most [`ROW_GROUP_ROWS`] rows.

use super::table::{Table, Values};
use anyhow::{bail, Context, Result};
use parquet::basic::{IntType, LogicalType, Repetition, Type as Physical};
use parquet::data_type::{DoubleType, Int32Type, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use std::sync::Arc;

/// Rows per row group: 100 000 ticks (100 s at 1 kHz), 25 MB of user columns.
pub const ROW_GROUP_ROWS: usize = 100_000;

fn column_type(name: &str, values: &Values) -> Result<Type> {
    let unsigned = |bits| {
        LogicalType::Integer(IntType {
            bit_width: bits,
            is_signed: false,
        })
    };
    let (physical, repetition, logical) = match values {
        Values::Tick(_) => (Physical::INT64, Repetition::REQUIRED, Some(unsigned(64))),
        Values::OptTick(_) => (Physical::INT64, Repetition::OPTIONAL, Some(unsigned(64))),
        Values::Flags(_) => (Physical::INT32, Repetition::REQUIRED, Some(unsigned(32))),
        Values::Float(_) => (Physical::DOUBLE, Repetition::REQUIRED, None),
    };
    Ok(Type::primitive_type_builder(name, physical)
        .with_repetition(repetition)
        .with_logical_type(logical)
        .build()?)
}

/// The Parquet schema of `table`, message name `name`.
pub fn schema(name: &str, table: &Table) -> Result<Type> {
    let fields = table
        .columns
        .iter()
        .map(|c| column_type(&c.name, &c.values).map(Arc::new))
        .collect::<Result<Vec<_>>>()?;
    Ok(Type::group_type_builder(name).with_fields(fields).build()?)
}

/// A u64 tick in Parquet's INT64: the bits as they are (the unsigned logical type
/// tells readers); ticks above 2^63 do not occur (runs are at most 5 000 000 ticks)
/// and are refused rather than wrapped.
fn tick_bits(t: u64) -> Result<i64> {
    i64::try_from(t).with_context(|| format!("tick {t} does not fit Parquet's INT64"))
}

/// Writes `table` to `w` as one Parquet file; `source` and `manifest` (JSON text)
/// go into the footer's key-value metadata.
pub fn write<W: std::io::Write + Send>(
    w: W,
    name: &str,
    table: &Table,
    source: &str,
    manifest: Option<&str>,
) -> Result<()> {
    let mut kv = vec![KeyValue::new(
        "hapticnet.source".to_string(),
        source.to_string(),
    )];
    if let Some(m) = manifest {
        kv.push(KeyValue::new(
            "hapticnet.manifest".to_string(),
            m.to_string(),
        ));
    }
    let props = WriterProperties::builder()
        .set_created_by(concat!("hapticnet ", env!("CARGO_PKG_VERSION")).to_string())
        .set_key_value_metadata(Some(kv))
        .build();
    let mut out = SerializedFileWriter::new(w, Arc::new(schema(name, table)?), Arc::new(props))?;
    // An empty table still gets one (empty) row group, so that readers see the schema.
    let groups: Vec<(usize, usize)> = if table.rows == 0 {
        vec![(0, 0)]
    } else {
        (0..table.rows)
            .step_by(ROW_GROUP_ROWS)
            .map(|s| (s, (s + ROW_GROUP_ROWS).min(table.rows)))
            .collect()
    };
    for (start, end) in groups {
        let mut rg = out.next_row_group()?;
        for c in &table.columns {
            let Some(mut col) = rg.next_column()? else {
                bail!("parquet writer ran out of columns at {}", c.name);
            };
            match &c.values {
                Values::Tick(v) => {
                    let bits = v[start..end]
                        .iter()
                        .map(|&t| tick_bits(t))
                        .collect::<Result<Vec<_>>>()?;
                    col.typed::<Int64Type>().write_batch(&bits, None, None)?;
                }
                Values::OptTick(v) => {
                    let part = &v[start..end];
                    let def: Vec<i16> = part.iter().map(|t| i16::from(t.is_some())).collect();
                    let bits = part
                        .iter()
                        .flatten()
                        .map(|&t| tick_bits(t))
                        .collect::<Result<Vec<_>>>()?;
                    col.typed::<Int64Type>()
                        .write_batch(&bits, Some(&def), None)?;
                }
                Values::Flags(v) => {
                    // The u32's bits in INT32; the UINT32 logical type reads them back.
                    let bits: Vec<i32> = v[start..end]
                        .iter()
                        .map(|&f| i32::from_ne_bytes(f.to_ne_bytes()))
                        .collect();
                    col.typed::<Int32Type>().write_batch(&bits, None, None)?;
                }
                Values::Float(v) => {
                    col.typed::<DoubleType>()
                        .write_batch(&v[start..end], None, None)?;
                }
            }
            col.close()?;
        }
        rg.close()?;
    }
    out.close()?;
    Ok(())
}
