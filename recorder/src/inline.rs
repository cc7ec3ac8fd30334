//! A recording written by its caller, with no thread and no channel: for the server,
//! which hosts up to `--max-sessions` sessions on one event loop.
//!
//! Why not [`crate::Recorder`] there: its 65 536-row channel is allocated up front
//! (65 536 × 168 B ≈ 10.5 MiB per session) and it owns a writer thread and two file
//! descriptors, which made every half-open session cost 10.5 MiB, a thread and 2 fds
//! (issue #13). Here a row is formatted into the same [`RowBoundaryFile`] buffer on
//! `push` and reaches the file at a row boundary at most every
//! [`crate::FLUSH_INTERVAL_MS`] (a page-cache `write` of about 100 rows per session
//! and interval at 1 kHz, on the server's loop): one fd, a few KiB of buffers, no
//! thread. The client's 1 kHz tick thread keeps [`crate::Recorder`], whose `push`
//! never touches a file.

use crate::{CsvRow, RecordError, RecordSummary, RowBoundaryFile};
use std::fs::File;
use std::path::{Path, PathBuf};

/// Bytes the pending buffer starts with (grows as needed; at 1 kHz about 20 KiB
/// accumulate per flush interval).
const START_PENDING: usize = 4 * 1024;

/// A CSV recording written on the caller's thread ([module docs](self)).
#[derive(Debug)]
pub struct InlineRecorder<R: CsvRow> {
    w: Option<csv::Writer<RowBoundaryFile>>,
    path: PathBuf,
    rows: u64,
    dropped: u64,
    error: Option<std::io::Error>,
    _row: std::marker::PhantomData<R>,
}

impl<R: CsvRow> InlineRecorder<R> {
    /// Creates `path` (and its directory) and writes the header (out at the first
    /// flush interval or at close).
    pub fn create(path: &Path) -> Result<InlineRecorder<R>, RecordError> {
        let io = |source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = File::create(path).map_err(io)?;
        let out = RowBoundaryFile::with_capacity(file, START_PENDING);
        let mut w = csv::WriterBuilder::new()
            .buffer_capacity(START_PENDING)
            .from_writer(out);
        w.write_record(R::header()).map_err(|e| io(e.into()))?;
        w.flush().map_err(io)?;
        Ok(InlineRecorder {
            w: Some(w),
            path: path.to_path_buf(),
            rows: 0,
            dropped: 0,
            error: None,
            _row: std::marker::PhantomData,
        })
    }

    /// Formats and buffers one row; after a write error every later row is counted
    /// as dropped and the error is returned by [`InlineRecorder::close`].
    pub fn push(&mut self, row: R) {
        let Some(w) = self.w.as_mut().filter(|_| self.error.is_none()) else {
            self.dropped += 1;
            return;
        };
        let r = w
            .write_record(row.fields())
            .map_err(std::io::Error::from)
            .and_then(|()| w.flush());
        match r {
            Ok(()) => self.rows += 1,
            Err(e) => {
                self.dropped += 1;
                self.error = Some(e);
            }
        }
    }

    /// Writes out what is pending, fsyncs and closes.
    pub fn close(mut self) -> Result<RecordSummary, RecordError> {
        let io = |source| RecordError::Io {
            path: self.path.clone(),
            source,
        };
        if let Some(e) = self.error.take() {
            return Err(io(e));
        }
        if let Some(mut w) = self.w.take() {
            w.flush().map_err(io)?;
            let mut inner = w.into_inner().map_err(|e| io(e.into_error()))?;
            inner.write_out().map_err(io)?;
            inner.file.sync_all().map_err(io)?;
        }
        Ok(RecordSummary {
            rows: self.rows,
            dropped: self.dropped,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim::netloop::record::ServerRow;

    #[test]
    fn inline_rows_round_trip_and_the_open_file_ends_at_a_row() {
        let dir = std::env::temp_dir().join(format!("hapticnet-inline-{}", std::process::id()));
        let path = dir.join("server.csv");
        let mut rec = InlineRecorder::<ServerRow>::create(&path).unwrap();
        for n in 0..2500u64 {
            rec.push(ServerRow {
                tick: n,
                t_s: n as f64 * 1e-3,
                ..Default::default()
            });
        }
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.is_empty() || bytes.last() == Some(&b'\n'));
        let s = rec.close().unwrap();
        assert_eq!((s.rows, s.dropped), (2500, 0));
        let back = crate::read_rows(&path, ServerRow::parse).unwrap();
        assert_eq!(back.len(), 2500);
        assert!(back.iter().enumerate().all(|(i, r)| r.tick == i as u64));
        std::fs::remove_dir_all(&dir).ok();
    }
}
