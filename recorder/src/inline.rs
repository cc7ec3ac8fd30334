//! Recordings for a server hosting many sessions on one event loop: rows are
//! formatted by the caller and written by one shared writer thread ([`WriterPool`]),
//! not by a thread per session.
//!
//! Why not [`crate::Recorder`] there: its 65 536-row channel is allocated up front
//! (65 536 × 168 B ≈ 10.5 MiB per session) and it owns a writer thread and two file
//! descriptors, which made every half-open session cost 10.5 MiB, a thread and 2 fds
//! (issue #13). Why not write on the event loop either: under I/O pressure (other
//! builds on the machine) a page-cache `write` can block for milliseconds in the
//! kernel's dirty-page throttling, and the loop would then answer every session late.
//! (`hapticnet loadgen --sessions 10` on this loaded VM could not separate the
//! variants: 0.9-11.8 % late replies with the old per-session threads, 2.6-19 % with
//! writes on the loop or with this pool, in alternating same-minute runs.)
//!
//! So [`InlineRecorder::push`] formats the row into the session's own buffer (whole
//! rows only) and, at most every [`crate::FLUSH_INTERVAL_MS`] or at 256 KiB, hands the
//! bytes to the pool with `try_send` (never blocks; a full queue drops those rows and
//! counts them). The pool's one thread writes each chunk at once (whole rows) and
//! fsyncs a file when its recorder closes. Per session: one fd and a few KiB.

use crate::{CsvRow, RecordError, RecordSummary};
use sim::netloop::record::AxisSet;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Chunks the pool's queue holds (each about 100 rows of one session).
pub const POOL_QUEUE: usize = 1024;
/// Bytes a recorder buffers before it hands them to the pool whatever the time.
const MAX_PENDING: usize = 256 * 1024;

enum Job {
    Write(Arc<File>, Vec<u8>, PathBuf),
    Close(Arc<File>, PathBuf),
}

/// One writer thread shared by every [`InlineRecorder`] made from it; dropping it
/// writes everything queued, then joins the thread.
#[derive(Debug)]
pub struct WriterPool {
    tx: Option<SyncSender<Job>>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for Job {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Job::Write(_, b, p) => write!(f, "Write({} B to {})", b.len(), p.display()),
            Job::Close(_, p) => write!(f, "Close({})", p.display()),
        }
    }
}

impl WriterPool {
    /// Starts the writer thread.
    pub fn new() -> std::io::Result<WriterPool> {
        let (tx, rx) = sync_channel::<Job>(POOL_QUEUE);
        let thread = std::thread::Builder::new()
            .name("recorder-pool".into())
            .spawn(move || drain(rx))?;
        Ok(WriterPool {
            tx: Some(tx),
            thread: Some(thread),
        })
    }

    fn sender(&self) -> SyncSender<Job> {
        self.tx.clone().expect("sender exists until drop")
    }
}

impl Drop for WriterPool {
    fn drop(&mut self) {
        self.tx.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn drain(rx: Receiver<Job>) {
    for job in rx {
        match job {
            Job::Write(f, bytes, path) => {
                if let Err(e) = (&*f).write_all(&bytes) {
                    tracing::error!("recording {}: {e}", path.display());
                }
            }
            Job::Close(f, path) => {
                if let Err(e) = f.sync_all() {
                    tracing::error!("recording {}: fsync: {e}", path.display());
                }
            }
        }
    }
}

/// A CSV writer into a fresh buffer (one per chunk handed to the pool).
fn row_writer() -> csv::Writer<Vec<u8>> {
    csv::WriterBuilder::new()
        .buffer_capacity(1024)
        .from_writer(Vec::with_capacity(4096))
}

/// A CSV recording formatted on the caller's thread and written by a
/// [`WriterPool`] ([module docs](self)).
#[derive(Debug)]
pub struct InlineRecorder<R: CsvRow> {
    w: csv::Writer<Vec<u8>>,
    file: Arc<File>,
    path: PathBuf,
    pool: SyncSender<Job>,
    /// Rows formatted but not yet handed to the pool.
    pending_rows: u64,
    /// The active axes whose columns are written.
    axes: AxisSet,
    last_send: Instant,
    rows: u64,
    dropped: u64,
    _row: std::marker::PhantomData<R>,
}

impl<R: CsvRow> InlineRecorder<R> {
    /// Creates `path` (and its directory) for a run with active `axes` (only their
    /// per-axis columns are written); the header goes out with the first chunk.
    pub fn create(
        path: &Path,
        pool: &WriterPool,
        axes: AxisSet,
    ) -> Result<InlineRecorder<R>, RecordError> {
        let io = |source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = File::create(path).map_err(io)?;
        let mut w = row_writer();
        w.write_record(R::header(axes)).map_err(|e| io(e.into()))?;
        w.flush().map_err(io)?;
        Ok(InlineRecorder {
            w,
            file: Arc::new(file),
            path: path.to_path_buf(),
            pool: pool.sender(),
            pending_rows: 0,
            axes,
            last_send: Instant::now(),
            rows: 0,
            dropped: 0,
            _row: std::marker::PhantomData,
        })
    }

    /// Formats one row; hands the buffered rows to the pool when the flush interval
    /// passed or the buffer is large.
    pub fn push(&mut self, row: R) {
        let r = self
            .w
            .write_record(row.fields(self.axes))
            .map_err(std::io::Error::from)
            .and_then(|()| self.w.flush());
        if r.is_err() {
            self.dropped += 1; // writing into a Vec fails only on a formatting error
            return;
        }
        self.pending_rows += 1;
        if self.w.get_ref().len() >= MAX_PENDING
            || self.last_send.elapsed() >= Duration::from_millis(crate::FLUSH_INTERVAL_MS)
        {
            self.send();
        }
    }

    /// Hands the buffered bytes (whole rows) to the pool; a full queue drops them.
    fn send(&mut self) {
        self.last_send = Instant::now();
        let w = std::mem::replace(&mut self.w, row_writer());
        let Ok(bytes) = w.into_inner() else {
            self.dropped += self.pending_rows;
            self.pending_rows = 0;
            return;
        };
        if bytes.is_empty() {
            return;
        }
        let job = Job::Write(self.file.clone(), bytes, self.path.clone());
        match self.pool.try_send(job) {
            Ok(()) => self.rows += self.pending_rows,
            Err(_) => self.dropped += self.pending_rows,
        }
        self.pending_rows = 0;
    }

    /// Hands the last rows to the pool and asks it to fsync and close the file.
    /// The summary counts rows handed to the pool (written in order before the
    /// fsync) and rows dropped.
    pub fn close(mut self) -> Result<RecordSummary, RecordError> {
        self.send();
        let close = Job::Close(self.file.clone(), self.path.clone());
        if self.pool.send(close).is_err() {
            return Err(RecordError::Io {
                path: self.path.clone(),
                source: std::io::Error::other("the recorder pool has stopped"),
            });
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

    const X: AxisSet = [true, false, false];

    #[test]
    fn pooled_rows_round_trip_in_order_for_two_files() {
        let dir = std::env::temp_dir().join(format!("hapticnet-inline-{}", std::process::id()));
        let pool = WriterPool::new().unwrap();
        let (pa, pb) = (dir.join("a.csv"), dir.join("b.csv"));
        let mut a = InlineRecorder::<ServerRow>::create(&pa, &pool, X).unwrap();
        let mut b = InlineRecorder::<ServerRow>::create(&pb, &pool, X).unwrap();
        for n in 0..2500u64 {
            let row = ServerRow {
                tick: n,
                t_s: n as f64 * 1e-3,
                ..Default::default()
            };
            a.push(row);
            if n % 2 == 0 {
                b.push(row);
            }
        }
        let sa = a.close().unwrap();
        let sb = b.close().unwrap();
        assert_eq!((sa.rows, sa.dropped), (2500, 0));
        assert_eq!((sb.rows, sb.dropped), (1250, 0));
        drop(pool); // writes everything queued
        let back = crate::read_rows::<ServerRow>(&pa, X).unwrap();
        assert_eq!(back.len(), 2500);
        assert!(back.iter().enumerate().all(|(i, r)| r.tick == i as u64));
        let back = crate::read_rows::<ServerRow>(&pb, X).unwrap();
        assert!(back.iter().enumerate().all(|(i, r)| r.tick == 2 * i as u64));
        std::fs::remove_dir_all(&dir).ok();
    }
}
