//! Follows a CSV that a recorder is still writing: each poll returns the rows
//! completed since the last one. The recorder writes whole rows only (at least
//! every 100 ms), so a line without its newline is simply not finished yet and is
//! read at a later poll. A file that does not exist yet is empty.

use std::io::{Read, Seek, SeekFrom};
use std::path::PathBuf;

/// A followed CSV file.
#[derive(Debug)]
pub struct Tail {
    path: PathBuf,
    offset: u64,
    /// The header line, once read.
    header: Option<String>,
    pending: Vec<u8>,
}

impl Tail {
    /// Follows `path` from its start.
    pub fn new(path: PathBuf) -> Tail {
        Tail {
            path,
            offset: 0,
            header: None,
            pending: Vec::new(),
        }
    }

    /// The header line, once a poll has read it (the columns are found by name in
    /// it).
    pub fn header(&self) -> Option<&str> {
        self.header.as_deref()
    }

    /// The data lines completed since the last poll (the header is kept apart, see
    /// [`Tail::header`]). An unreadable or missing file gives none.
    pub fn poll(&mut self) -> Vec<String> {
        let Ok(mut f) = std::fs::File::open(&self.path) else {
            return Vec::new();
        };
        if f.seek(SeekFrom::Start(self.offset)).is_err() {
            return Vec::new();
        }
        let mut buf = Vec::new();
        if let Ok(n) = f.read_to_end(&mut buf) {
            self.offset += n as u64;
        }
        self.pending.extend_from_slice(&buf);
        let Some(last_nl) = self.pending.iter().rposition(|&b| b == b'\n') else {
            return Vec::new();
        };
        let complete: Vec<u8> = self.pending.drain(..=last_nl).collect();
        let mut lines = Vec::new();
        for line in String::from_utf8_lossy(&complete).lines() {
            if self.header.is_none() {
                self.header = Some(line.to_string());
                continue;
            }
            lines.push(line.to_string());
        }
        lines
    }
}

/// A [`Tail`] of a recording read as rows of type `R`: the x columns are found by
/// name in the header once it is read; a header without them is reported once (as
/// `what`) and the file gives no rows.
#[derive(Debug)]
pub struct RowTail<R> {
    tail: Tail,
    what: String,
    columns: Option<Result<sim::netloop::record::Columns, ()>>,
    row: std::marker::PhantomData<R>,
}

impl<R: sim::netloop::record::RecordRow> RowTail<R> {
    /// Follows `path`; `what` names it in the one warning a bad header gives.
    pub fn new(path: PathBuf, what: String) -> RowTail<R> {
        RowTail {
            tail: Tail::new(path),
            what,
            columns: None,
            row: std::marker::PhantomData,
        }
    }

    /// The rows completed since the last poll (lines that do not parse are skipped).
    pub fn poll(&mut self) -> Vec<R> {
        let lines = self.tail.poll();
        if let (None, Some(h)) = (&self.columns, self.tail.header()) {
            let h: Vec<&str> = h.split(',').collect();
            self.columns = Some(R::columns(&h, [true, false, false]).map_err(|e| {
                tracing::warn!("live view: {}: {e}; not shown", self.what);
            }));
        }
        let Some(Ok(cols)) = &self.columns else {
            return Vec::new();
        };
        lines
            .iter()
            .filter_map(|l| R::parse(cols, &l.split(',').collect::<Vec<_>>()).ok())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn only_completed_lines_come_out_and_each_once() {
        let dir = std::env::temp_dir().join(format!("hapticnet-tail-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("user1.csv");
        let _ = std::fs::remove_file(&p);
        let mut t = Tail::new(p.clone());
        assert!(t.poll().is_empty(), "a missing file is empty");
        let mut f = std::fs::File::create(&p).unwrap();
        write!(f, "tick,t_s\n0,0.0\n1,0.0").unwrap();
        f.flush().unwrap();
        assert_eq!(t.poll(), vec!["0,0.0"]);
        assert_eq!(t.header(), Some("tick,t_s"));
        write!(f, "01\n2,0.002\n").unwrap();
        f.flush().unwrap();
        assert_eq!(t.poll(), vec!["1,0.001", "2,0.002"]);
        assert!(t.poll().is_empty());
        std::fs::remove_dir_all(&dir).ok();
    }
}
