//! Incremental CSV recording for the 1 kHz loops.
//!
//! The loop hands each row (a small `Copy` struct) to a bounded channel with
//! `try_send`, which never blocks and never allocates; a writer thread formats the
//! rows, writes them through a buffer, flushes at least every 100 ms (so a crash loses
//! at most the last flush interval) and fsyncs on close. A full channel drops the row
//! and counts it; the count is reported at close.
//!
//! **Whole rows only.** Bytes reach the file only at row boundaries ([`RowBoundaryFile`]),
//! one `write` per batch. The kernel may still cut a write short if the process is
//! killed during it (or a reader may look while it is in progress), so a file can end
//! in a torn line; [`read_rows`] drops such a torn last line and returns every
//! complete row: a killed writer loses at most its last flush interval.

use sim::netloop::record::{AxisSet, RecordRow};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, SyncSender, TryRecvError, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

mod inline;
pub use inline::{InlineRecorder, WriterPool};

/// Longest time between flushes, ms.
pub const FLUSH_INTERVAL_MS: u64 = 100;
/// How long the writer sleeps between drains of the channel, ms (10 rows at 1 kHz;
/// the channel holds [`CHANNEL_ROWS`]).
pub const POLL_INTERVAL_MS: u64 = 10;
/// Rows buffered between the loop and the writer.
pub const CHANNEL_ROWS: usize = 65_536;

/// Errors of the recorder.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created or written.
    #[error("recording {path}: {source}")]
    Io {
        /// File path.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
}

/// The file side of a recording: buffers bytes and writes them to the file only
/// when told a row ended (`flush`, which the CSV writer calls once per row here), at
/// most every [`FLUSH_INTERVAL_MS`] or when 256 KiB are pending.
#[derive(Debug)]
pub struct RowBoundaryFile {
    file: File,
    pending: Vec<u8>,
    last_write: Instant,
}

impl RowBoundaryFile {
    const MAX_PENDING: usize = 256 * 1024;

    fn new(file: File) -> RowBoundaryFile {
        RowBoundaryFile {
            file,
            pending: Vec::with_capacity(Self::MAX_PENDING),
            last_write: Instant::now(),
        }
    }

    /// Writes everything pending (whole rows) to the file.
    fn write_out(&mut self) -> std::io::Result<()> {
        use std::io::Write;
        if !self.pending.is_empty() {
            self.file.write_all(&self.pending)?;
            self.pending.clear();
        }
        self.last_write = Instant::now();
        Ok(())
    }
}

impl std::io::Write for RowBoundaryFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.pending.extend_from_slice(buf);
        Ok(buf.len())
    }

    /// A row boundary: write out if the interval passed or the buffer is large.
    fn flush(&mut self) -> std::io::Result<()> {
        if self.pending.len() >= Self::MAX_PENDING
            || self.last_write.elapsed() >= Duration::from_millis(FLUSH_INTERVAL_MS)
        {
            self.write_out()?;
        }
        Ok(())
    }
}

/// A row that can be recorded from the loop: a [`RecordRow`] (its columns, written
/// for the active axes only) that is cheap to hand to the writer thread.
pub trait CsvRow: RecordRow + Copy + Send + 'static {}

impl<R: RecordRow + Copy + Send + 'static> CsvRow for R {}

/// What a closed recorder reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecordSummary {
    /// Rows written.
    pub rows: u64,
    /// Rows dropped because the channel was full.
    pub dropped: u64,
}

/// The loop-side handle: cheap to clone, `push` never blocks.
#[derive(Debug, Clone)]
pub struct RowSink<R: CsvRow> {
    tx: SyncSender<R>,
    dropped: Arc<AtomicU64>,
}

impl<R: CsvRow> RowSink<R> {
    /// Queues a row; returns false (and counts it) if the writer is behind.
    #[inline]
    pub fn push(&self, row: R) -> bool {
        match self.tx.try_send(row) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }
}

/// The owner of a recording file and its writer thread.
#[derive(Debug)]
pub struct Recorder<R: CsvRow> {
    sink: Option<RowSink<R>>,
    thread: Option<JoinHandle<Result<u64, RecordError>>>,
    dropped: Arc<AtomicU64>,
}

impl<R: CsvRow> Recorder<R> {
    /// Creates `path` (and its directory), writes the header with the columns of the
    /// active `axes` only, starts the writer.
    pub fn create(path: &Path, axes: AxisSet) -> Result<Recorder<R>, RecordError> {
        let io = |source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = File::create(path).map_err(io)?;
        let (tx, rx) = sync_channel::<R>(CHANNEL_ROWS);
        let p = path.to_path_buf();
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || -> Result<u64, RecordError> {
                let io = |source| RecordError::Io {
                    path: p.clone(),
                    source,
                };
                let mut w =
                    csv::Writer::from_writer(RowBoundaryFile::new(file.try_clone().map_err(io)?));
                w.write_record(R::header(axes)).map_err(|e| io(e.into()))?;
                // Each flush hands whole rows to the RowBoundaryFile, which writes
                // them out at most every FLUSH_INTERVAL_MS.
                w.flush().map_err(io)?;
                let mut rows = 0u64;
                // Poll, never block on the channel: a writer blocked in `recv` is
                // woken (a futex syscall and a context switch) by every row pushed,
                // which at 1 kHz per session dominated the server's CPU. Sleeping
                // between drains leaves no waiter to wake, so `push` stays a plain
                // enqueue.
                loop {
                    let mut disconnected = false;
                    loop {
                        match rx.try_recv() {
                            Ok(r) => {
                                w.write_record(r.fields(axes)).map_err(|e| io(e.into()))?;
                                rows += 1;
                            }
                            Err(TryRecvError::Empty) => break,
                            Err(TryRecvError::Disconnected) => {
                                disconnected = true;
                                break;
                            }
                        }
                    }
                    w.flush().map_err(io)?;
                    if disconnected {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(POLL_INTERVAL_MS));
                }
                w.flush().map_err(io)?;
                let mut inner = w.into_inner().map_err(|e| io(e.into_error()))?;
                inner.write_out().map_err(io)?;
                file.sync_all().map_err(io)?;
                Ok(rows)
            })
            .map_err(io)?;
        let dropped = Arc::new(AtomicU64::new(0));
        Ok(Recorder {
            sink: Some(RowSink {
                tx,
                dropped: dropped.clone(),
            }),
            thread: Some(thread),
            dropped,
        })
    }

    /// A handle for the loop.
    pub fn sink(&self) -> RowSink<R> {
        self.sink.clone().expect("sink exists until close")
    }

    /// Flushes, fsyncs and closes; waits for the writer. Every sink must be dropped
    /// first, or this waits for them.
    pub fn close(mut self) -> Result<RecordSummary, RecordError> {
        self.sink.take();
        let rows = match self.thread.take() {
            Some(t) => t.join().unwrap_or(Ok(0))?,
            None => 0,
        };
        Ok(RecordSummary {
            rows,
            dropped: self.dropped.load(Ordering::Relaxed),
        })
    }
}

/// Writes a whole table at once (offline results), in the same format as a recording
/// (the columns of the active `axes` only).
pub fn write_rows<R: RecordRow>(path: &Path, rows: &[R], axes: AxisSet) -> Result<(), RecordError> {
    let io = |source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_path(path).map_err(|e| io(e.into()))?;
    w.write_record(R::header(axes)).map_err(|e| io(e.into()))?;
    for r in rows {
        w.write_record(r.fields(axes)).map_err(|e| io(e.into()))?;
    }
    w.flush().map_err(io)
}

/// Reads a recorded CSV back into rows, finding the columns by header name: the
/// per-axis columns of the axes in `need` (a run's active axes) must be there, those
/// of other axes are ignored (read as 0), so a file of any layout with the needed
/// columns reads back, the older all-axes one included.
///
/// A file whose last line has no newline was cut mid-write (the writer was killed
/// while a write was in progress, or the file is read while one is): that torn last
/// line is dropped, and every complete row before it is returned. A header without a
/// needed column is an error naming the column and the file; any other bad row is an
/// error naming the file and row.
pub fn read_rows<R: RecordRow>(path: &Path, need: AxisSet) -> Result<Vec<R>, String> {
    let mut bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if !bytes.is_empty() && bytes.last() != Some(&b'\n') {
        let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        bytes.truncate(keep);
    }
    let mut rd = csv::Reader::from_reader(bytes.as_slice());
    let header = rd
        .headers()
        .map_err(|e| format!("{} header: {e}", path.display()))?
        .clone();
    let header: Vec<&str> = header.iter().collect();
    let cols = R::columns(&header, need).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = Vec::new();
    for (i, rec) in rd.records().enumerate() {
        let rec = rec.map_err(|e| format!("{} row {}: {e}", path.display(), i + 2))?;
        let f: Vec<&str> = rec.iter().collect();
        out.push(
            R::parse(&cols, &f).map_err(|e| format!("{} row {}: {e}", path.display(), i + 2))?,
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim::netloop::record::UserRow;

    const X: AxisSet = [true, false, false];

    #[test]
    fn rows_round_trip_through_a_file() {
        let dir = std::env::temp_dir().join(format!("hapticnet-rec-{}", std::process::id()));
        let path = dir.join("user1.csv");
        let rec = Recorder::<UserRow>::create(&path, X).unwrap();
        let sink = rec.sink();
        for n in 0..500u64 {
            let mut r = UserRow {
                tick: n,
                ..Default::default()
            };
            r.x[0] = n as f64 * 0.1;
            assert!(sink.push(r));
        }
        drop(sink);
        let s = rec.close().unwrap();
        assert_eq!(s.rows, 500);
        let back = read_rows::<UserRow>(&path, X).unwrap();
        assert_eq!(back.len(), 500);
        assert_eq!(back[7].x[0], 0.7000000000000001);
        std::fs::remove_dir_all(&dir).ok();
    }

    /// Mid-run (nothing closed), the file holds only whole rows, however the bytes
    /// were split by the CSV writer's internal buffer.
    #[test]
    fn open_file_holds_only_whole_rows() {
        let dir = std::env::temp_dir().join(format!("hapticnet-rec-open-{}", std::process::id()));
        let path = dir.join("user1.csv");
        let rec = Recorder::<UserRow>::create(&path, X).unwrap();
        let sink = rec.sink();
        for n in 0..3000u64 {
            let mut r = UserRow {
                tick: n,
                ..Default::default()
            };
            r.c[0] = 1.0 / (n as f64 + 3.0);
            assert!(sink.push(r));
        }
        // Let at least one interval pass so some rows are written out.
        let limit = Instant::now() + Duration::from_secs(20);
        while std::fs::metadata(&path).map_or(0, |m| m.len()) == 0 {
            assert!(Instant::now() < limit, "nothing written");
            std::thread::sleep(Duration::from_millis(10));
        }
        // Read while the writer may be mid-write: the bytes on disk end at a row
        // boundary (the property itself; `read_rows` would hide a torn line), and the
        // rows are complete and in order. A read that overlaps a `write` in progress
        // can see part of it (the module docs say so; seen once under load in CI), so
        // a read that ends mid-row is taken again: the file at rest must end at a row.
        let mut bytes = std::fs::read(&path).unwrap();
        for _ in 0..100 {
            if bytes.last() == Some(&b'\n') {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
            bytes = std::fs::read(&path).unwrap();
        }
        assert_eq!(bytes.last(), Some(&b'\n'), "the open file ends mid-row");
        let rows = read_rows::<UserRow>(&path, X).unwrap();
        assert!(rows.iter().enumerate().all(|(i, r)| r.tick == i as u64));
        drop(sink);
        assert_eq!(rec.close().unwrap().rows, 3000);
        assert_eq!(read_rows::<UserRow>(&path, X).unwrap().len(), 3000);
        std::fs::remove_dir_all(&dir).ok();
    }

    /// A file cut in the middle of a row (a killed writer) reads as its complete
    /// rows; a malformed complete row is still an error.
    #[test]
    fn torn_last_line_is_dropped_bad_rows_are_errors() {
        let dir = std::env::temp_dir().join(format!("hapticnet-rec-torn-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("user1.csv");
        let rows: Vec<UserRow> = (0..5u64)
            .map(|n| UserRow {
                tick: n,
                ..Default::default()
            })
            .collect();
        write_rows(&path, &rows, X).unwrap();
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str("5,0.005,1.0,0.3");
        std::fs::write(&path, &text).unwrap();
        assert_eq!(read_rows::<UserRow>(&path, X).unwrap().len(), 5);
        text.push('\n');
        std::fs::write(&path, &text).unwrap();
        assert!(read_rows::<UserRow>(&path, X)
            .unwrap_err()
            .contains("row 7"));
        std::fs::remove_dir_all(&dir).ok();
    }

    /// An x-only file read by a reader that needs all three axes is refused, the
    /// error naming the missing column and the file; read for x it is fine.
    #[test]
    fn a_header_without_a_needed_column_is_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("hapticnet-rec-cols-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("user2.csv");
        write_rows(&path, &[UserRow::default()], X).unwrap();
        let e = read_rows::<UserRow>(&path, [true; 3]).unwrap_err();
        assert!(e.contains("`R_y`") && e.contains("user2.csv"), "{e}");
        assert_eq!(read_rows::<UserRow>(&path, X).unwrap().len(), 1);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn missing_file_is_a_clear_error() {
        let e = read_rows::<UserRow>(Path::new("/nonexistent/user1.csv"), X).unwrap_err();
        assert!(e.contains("/nonexistent/user1.csv"), "{e}");
    }
}
