//! A recorded CSV (`user1.csv`, `user2.csv`, `server.csv`) read into typed columns:
//! the columns of the run's active axes, found by name in the header (a recording
//! holds only those; an older one holds all three axes, and the inactive axes'
//! columns are left out), every value parsed back to the `f64`/integer the recorder
//! formatted (floats are written in Rust's shortest round-trip form, so parsing
//! gives the identical bits).
//!
//! Unlike `recorder::read_rows`, which drops a torn last line so that `check` can
//! judge a run that was cut off, export refuses a file whose last line has no
//! newline: an exported table would silently lack a row.

use anyhow::{bail, Context, Result};
use std::path::Path;

/// What one column holds, decided by its name in the recorder's header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `tick`: the tick number, a non-negative integer.
    Tick,
    /// A `*_tick_*` column: the tick of a sample used; `-1` in the CSV (no sample
    /// yet) is `None`.
    OptTick,
    /// `flags`: the `FLAG_*` bits, an unsigned 32-bit integer.
    Flags,
    /// Every other column: an `f64` in the unit its name and `docs/experiments.md` give.
    Float,
}

impl Kind {
    /// The kind of the column named `name`.
    pub fn of(name: &str) -> Kind {
        if name == "tick" {
            Kind::Tick
        } else if name == "flags" {
            Kind::Flags
        } else if name.contains("_tick_") {
            Kind::OptTick
        } else {
            Kind::Float
        }
    }
}

/// The values of one column, typed by its [`Kind`].
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// [`Kind::Tick`] values.
    Tick(Vec<u64>),
    /// [`Kind::OptTick`] values.
    OptTick(Vec<Option<u64>>),
    /// [`Kind::Flags`] values.
    Flags(Vec<u32>),
    /// [`Kind::Float`] values.
    Float(Vec<f64>),
}

/// One column: its CSV name and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// The column's name in the CSV header.
    pub name: String,
    /// Its values, one per row.
    pub values: Values,
}

/// A whole recorded table.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The columns, in CSV order.
    pub columns: Vec<Column>,
    /// The number of rows.
    pub rows: usize,
}

impl Table {
    /// The column named `name`, if the table has one.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// The `t_s` column (nominal time n·T, s), which every recording has.
    pub fn times_s(&self) -> Result<&[f64]> {
        match self.column("t_s").map(|c| &c.values) {
            Some(Values::Float(v)) => Ok(v),
            _ => bail!("the table has no t_s column"),
        }
    }
}

/// Reads the columns `expected` (the recorder's `user_header(axes)` or
/// `server_header(axes)` for the run's active axes), in that order, from a recorded
/// CSV, finding each by name in its header. Columns of the header that are in
/// `known` (every column a recording can have: the all-axes header) but not in
/// `expected` are left out.
///
/// Errors (each naming the file): a missing or unreadable file, an empty file, a
/// header without an expected column (named) or with a column not in `known`, a
/// last line without a newline (the file was cut mid-write), a row with the wrong
/// number of fields, a value that does not parse as its column's kind.
pub fn read(path: &Path, expected: &[String], known: &[String]) -> Result<Table> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if bytes.is_empty() {
        bail!("{}: empty file (no header)", path.display());
    }
    if bytes.last() != Some(&b'\n') {
        bail!(
            "{}: truncated: the last line has no newline (the file was cut mid-write); \
             export refuses a partial row rather than drop it silently",
            path.display()
        );
    }
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(bytes.as_slice());
    let header: Vec<String> = rd
        .headers()
        .with_context(|| format!("{}: reading the header", path.display()))?
        .iter()
        .map(str::to_string)
        .collect();
    if let Some(odd) = header.iter().find(|h| !known.contains(h)) {
        bail!(
            "{}: unexpected header (not a hapticnet recording of this version): column `{odd}`",
            path.display()
        );
    }
    // Field index of each expected column.
    let mut at = Vec::with_capacity(expected.len());
    for name in expected {
        match header.iter().position(|h| h == name) {
            Some(i) => at.push(i),
            None => bail!(
                "{}: no column `{name}` in the header (the run's active axes need it)",
                path.display()
            ),
        }
    }
    let mut columns: Vec<Column> = expected
        .iter()
        .map(|name| Column {
            name: name.clone(),
            values: match Kind::of(name) {
                Kind::Tick => Values::Tick(Vec::new()),
                Kind::OptTick => Values::OptTick(Vec::new()),
                Kind::Flags => Values::Flags(Vec::new()),
                Kind::Float => Values::Float(Vec::new()),
            },
        })
        .collect();
    let mut rows = 0;
    for (i, rec) in rd.records().enumerate() {
        // Line i + 2: the header is line 1.
        let line = i + 2;
        let rec = rec.with_context(|| format!("{} line {line}", path.display()))?;
        if rec.len() != header.len() {
            bail!(
                "{} line {line}: {} fields, the header has {}",
                path.display(),
                rec.len(),
                header.len()
            );
        }
        for (col, &i) in columns.iter_mut().zip(&at) {
            push(&mut col.values, &rec[i])
                .with_context(|| format!("{} line {line}, column {}", path.display(), col.name))?;
        }
        rows += 1;
    }
    Ok(Table { columns, rows })
}

fn push(values: &mut Values, field: &str) -> Result<()> {
    match values {
        Values::Tick(v) => v.push(
            field
                .parse()
                .with_context(|| format!("bad tick '{field}'"))?,
        ),
        Values::OptTick(v) => v.push(if field == "-1" {
            None
        } else {
            Some(
                field
                    .parse()
                    .with_context(|| format!("bad tick '{field}'"))?,
            )
        }),
        Values::Flags(v) => v.push(
            field
                .parse()
                .with_context(|| format!("bad flags '{field}'"))?,
        ),
        Values::Float(v) => v.push(
            field
                .parse()
                .with_context(|| format!("bad number '{field}'"))?,
        ),
    }
    Ok(())
}

/// Nanoseconds from seconds, for MCAP's log and publish times: `t_s` rounded to
/// the nearest ns (exact for every tick of a 1 kHz or 100 Hz loop). A negative or
/// non-finite time is an error.
pub fn ns_from_s(t_s: f64) -> Result<u64> {
    if !(0.0..=1.8e10).contains(&t_s) {
        bail!("time {t_s} s cannot be an MCAP timestamp");
    }
    Ok((t_s * 1e9).round() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str, text: &str) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("hapticnet-export-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn hdr() -> Vec<String> {
        ["tick", "t_s", "xj_tick_x", "flags"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    #[test]
    fn values_are_typed_by_column_name() {
        let p = temp(
            "ok.csv",
            "tick,t_s,xj_tick_x,flags\n0,0.0,-1,0\n1,0.001,0,5\n",
        );
        let t = read(&p, &hdr(), &hdr()).unwrap();
        assert_eq!(t.rows, 2);
        assert_eq!(t.columns[0].values, Values::Tick(vec![0, 1]));
        assert_eq!(t.columns[1].values, Values::Float(vec![0.0, 0.001]));
        assert_eq!(t.columns[2].values, Values::OptTick(vec![None, Some(0)]));
        assert_eq!(t.columns[3].values, Values::Flags(vec![0, 5]));
    }

    #[test]
    fn a_torn_last_line_is_refused() {
        let p = temp("torn.csv", "tick,t_s,xj_tick_x,flags\n0,0.0,-1,0\n1,0.0");
        let e = format!("{:#}", read(&p, &hdr(), &hdr()).unwrap_err());
        assert!(e.contains("truncated"), "{e}");
    }

    #[test]
    fn a_wrong_header_a_short_row_and_a_bad_value_are_refused() {
        let p = temp("hdr.csv", "tick,t_s,flags\n0,0.0,0\n");
        assert!(format!("{:#}", read(&p, &hdr(), &hdr()).unwrap_err()).contains("`xj_tick_x`"));
        let p = temp("odd.csv", "tick,t_s,xj_tick_x,flags,what\n0,0.0,-1,0,1\n");
        assert!(
            format!("{:#}", read(&p, &hdr(), &hdr()).unwrap_err()).contains("unexpected header")
        );
        let p = temp("short.csv", "tick,t_s,xj_tick_x,flags\n0,0.0\n");
        assert!(format!("{:#}", read(&p, &hdr(), &hdr()).unwrap_err()).contains("line 2"));
        let p = temp("bad.csv", "tick,t_s,xj_tick_x,flags\n0,zero,-1,0\n");
        let e = format!("{:#}", read(&p, &hdr(), &hdr()).unwrap_err());
        assert!(e.contains("column t_s") && e.contains("bad number"), "{e}");
        let p = temp("neg.csv", "tick,t_s,xj_tick_x,flags\n0,0.0,-2,0\n");
        assert!(read(&p, &hdr(), &hdr()).is_err());
        let p = temp("empty.csv", "");
        assert!(format!("{:#}", read(&p, &hdr(), &hdr()).unwrap_err()).contains("empty"));
    }

    /// By name: the columns come out in the expected order whatever the file's, the
    /// known columns not expected are left out, and a missing one is named.
    #[test]
    fn columns_are_found_by_name_and_a_missing_one_is_named() {
        let known: Vec<String> = ["tick", "t_s", "xj_tick_x", "xj_tick_y", "flags"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let p = temp(
            "order.csv",
            "flags,xj_tick_y,t_s,tick,xj_tick_x\n5,3,0.5,9,-1\n",
        );
        let t = read(&p, &hdr(), &known).unwrap();
        let names: Vec<&str> = t.columns.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["tick", "t_s", "xj_tick_x", "flags"]);
        assert_eq!(t.columns[0].values, Values::Tick(vec![9]));
        assert_eq!(t.columns[2].values, Values::OptTick(vec![None]));
        let p = temp("noxj.csv", "tick,t_s,xj_tick_y,flags\n0,0.0,-1,0\n");
        let e = format!("{:#}", read(&p, &hdr(), &known).unwrap_err());
        assert!(e.contains("`xj_tick_x`") && e.contains("noxj.csv"), "{e}");
    }

    #[test]
    fn times_become_whole_nanoseconds() {
        assert_eq!(ns_from_s(0.0).unwrap(), 0);
        assert_eq!(ns_from_s(0.001).unwrap(), 1_000_000);
        assert_eq!(ns_from_s(4.999).unwrap(), 4_999_000_000);
        assert!(ns_from_s(-0.001).is_err());
        assert!(ns_from_s(f64::NAN).is_err());
    }
}
