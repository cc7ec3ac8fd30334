//! `run --live [ADDR]`: a page on loopback (axum, server-sent events) that streams
//! a running session: C and X of both users, the lateness histogram, the
//! effective-delay counts, the predicted rate (and the realized one once `check`
//! has it), watchdog and safety events. See `docs/live.md`.
//!
//! The 1 kHz loops are not touched: they run in the client processes, whose
//! recorders write whole rows to `user1.csv`/`user2.csv` at least every 100 ms. A
//! tailer thread here follows those files (the recorder's side), feeds the sans-IO
//! [`feed::Feed`] and publishes one frame per 1/30 s into a bounded tokio
//! `broadcast` channel, which drops the oldest frames for a subscriber that falls
//! behind (a slow browser never holds back the tailer, let alone a tick).

pub mod feed;
pub mod tail;

use anyhow::{bail, Context, Result};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::Html;
use axum::routing::get;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;
use tokio::sync::broadcast;

/// Default address of `run --live` without a value.
pub const DEFAULT_ADDR: &str = "127.0.0.1:7780";

/// Frames a subscriber may fall behind before its oldest are dropped (≈ 2 s).
const CHANNEL_FRAMES: usize = 64;

/// Frames kept for a page that connects late (≈ 20 s at 30 frames/s).
const HISTORY_FRAMES: usize = 600;

/// The page, with uPlot (MIT, vendored from the npm package `uplot` 1.6.32) inlined.
fn page() -> String {
    include_str!("page.html")
        .replace("/*UPLOT_CSS*/", include_str!("assets/uPlot.min.css"))
        .replace("/*UPLOT_JS*/", include_str!("assets/uPlot.iife.min.js"))
}

/// What the web handlers share: the recent frames and the live channel (None
/// once the run is over).
struct Shared {
    history: std::collections::VecDeque<Arc<str>>,
    tx: Option<broadcast::Sender<Arc<str>>>,
}

type State = Arc<Mutex<Shared>>;

/// A running live view. Dropping it stops it; [`Live::finish`] first publishes the
/// last frame with the realized rate.
pub struct Live {
    addr: SocketAddr,
    done_tx: Option<mpsc::Sender<Option<f64>>>,
    tailer: Option<std::thread::JoinHandle<()>>,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    server: Option<std::thread::JoinHandle<()>>,
}

impl Live {
    /// The address it serves on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Publishes the final frame (the rows recorded last and `realized_rho`), then
    /// stops serving. Pages keep what they show.
    pub fn finish(mut self, realized_rho: Option<f64>) {
        if let Some(tx) = self.done_tx.take() {
            let _ = tx.send(realized_rho);
        }
        self.stop();
    }

    fn stop(&mut self) {
        self.done_tx = None; // a tailer still running sees the hang-up and stops
        if let Some(t) = self.tailer.take() {
            let _ = t.join();
        }
        if let Some(s) = self.shutdown.take() {
            // Let the subscribed pages read the last frame before the server goes.
            std::thread::sleep(Duration::from_millis(200));
            let _ = s.send(());
        }
        if let Some(s) = self.server.take() {
            let _ = s.join();
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Starts the live view of the run recorded in `dir` on `addr` (loopback only:
/// the page has no authentication). `period_s`: the loop period T, if known;
/// `predicted_rho`: the prediction, per tick.
pub fn start(
    addr: SocketAddr,
    dir: &Path,
    period_s: Option<f64>,
    predicted_rho: Option<f64>,
) -> Result<Live> {
    if !addr.ip().is_loopback() {
        bail!("--live {addr}: the live view serves on loopback only (127.0.0.0/8 or ::1)");
    }
    let listener =
        std::net::TcpListener::bind(addr).with_context(|| format!("--live: bind {addr}"))?;
    listener.set_nonblocking(true)?;
    let addr = listener.local_addr()?;
    let (tx, _) = broadcast::channel(CHANNEL_FRAMES);
    let state: State = Arc::new(Mutex::new(Shared {
        history: Default::default(),
        tx: Some(tx),
    }));
    let (done_tx, done_rx) = mpsc::channel();
    let files = [dir.join("user1.csv"), dir.join("user2.csv")];
    let st = state.clone();
    let tailer = std::thread::Builder::new()
        .name("live-tail".into())
        .spawn(move || follow(files, period_s, predicted_rho, done_rx, st))?;
    let (shutdown, shutdown_rx) = tokio::sync::oneshot::channel::<()>();
    let server = std::thread::Builder::new()
        .name("live-http".into())
        .spawn(move || {
            if let Err(e) = serve(listener, state, shutdown_rx) {
                tracing::warn!("live view: {e:#}");
            }
        })?;
    Ok(Live {
        addr,
        done_tx: Some(done_tx),
        tailer: Some(tailer),
        shutdown: Some(shutdown),
        server: Some(server),
    })
}

/// Publishes one frame to the history and the channel.
fn publish(state: &State, frame: String) {
    let frame: Arc<str> = frame.into();
    let mut s = state.lock().unwrap_or_else(|e| e.into_inner());
    if s.history.len() == HISTORY_FRAMES {
        s.history.pop_front();
    }
    s.history.push_back(frame.clone());
    if let Some(tx) = &s.tx {
        // An error only means no page is subscribed right now.
        let _ = tx.send(frame);
    }
}

/// The tailer: every 1/30 s, the rows recorded since the last frame go into the
/// feed and one frame comes out; on `done`, a last frame, then the channel closes.
fn follow(
    files: [PathBuf; 2],
    period_s: Option<f64>,
    predicted_rho: Option<f64>,
    done: mpsc::Receiver<Option<f64>>,
    state: State,
) {
    use sim::netloop::record::{Columns, RecordRow, UserRow};
    let mut tails = files.map(tail::Tail::new);
    // Found by name in each file's header once it is read (the feed shows x only);
    // a header without them is reported once and that file is not shown.
    let mut columns: [Option<Result<Columns, ()>>; 2] = [None, None];
    let mut f = feed::Feed::new(period_s, predicted_rho);
    let frame = Duration::from_secs_f64(1.0 / feed::FRAME_HZ);
    loop {
        let finished = match done.recv_timeout(frame) {
            Ok(realized) => {
                f.set_realized(realized);
                true
            }
            Err(mpsc::RecvTimeoutError::Timeout) => false,
            Err(mpsc::RecvTimeoutError::Disconnected) => true,
        };
        for (i, t) in tails.iter_mut().enumerate() {
            let lines = t.poll();
            if let (None, Some(h)) = (&columns[i], t.header()) {
                let h: Vec<&str> = h.split(',').collect();
                columns[i] = Some(UserRow::columns(&h, [true, false, false]).map_err(|e| {
                    tracing::warn!("live view: user{}.csv: {e}; not shown", i + 1);
                }));
            }
            let Some(Ok(cols)) = &columns[i] else {
                continue;
            };
            for line in lines {
                let fields: Vec<&str> = line.split(',').collect();
                if let Ok(row) = UserRow::parse(cols, &fields) {
                    f.push(i as u8 + 1, &row);
                }
            }
        }
        match serde_json::to_string(&f.take_update(finished)) {
            Ok(j) => publish(&state, j),
            Err(e) => tracing::warn!("live frame: {e}"),
        }
        if finished {
            break;
        }
    }
    state.lock().unwrap_or_else(|e| e.into_inner()).tx = None;
}

/// The HTTP side: `/` the page, `/events` the SSE stream (history first, then live).
fn serve(
    listener: std::net::TcpListener,
    state: State,
    shutdown: tokio::sync::oneshot::Receiver<()>,
) -> Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::from_std(listener)?;
        let html = page();
        let app = axum::Router::new()
            .route("/", get(move || async move { Html(html) }))
            .route(
                "/events",
                get(move || {
                    let state = state.clone();
                    async move { events(state) }
                }),
            );
        axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = shutdown.await;
            })
            .await?;
        Ok(())
    })
}

/// The SSE stream of one page: the kept history, then the live frames.
fn events(state: State) -> impl axum::response::IntoResponse {
    let (history, rx) = {
        let s = state.lock().unwrap_or_else(|e| e.into_inner());
        (
            s.history.iter().cloned().collect::<Vec<_>>(),
            s.tx.as_ref().map(|t| t.subscribe()),
        )
    };
    let stream =
        futures_util::stream::unfold((history.into_iter(), rx), |(mut hist, mut rx)| async move {
            if let Some(f) = hist.next() {
                return Some((
                    Ok::<_, std::convert::Infallible>(Event::default().data(&*f)),
                    (hist, rx),
                ));
            }
            let r = rx.as_mut()?;
            loop {
                match r.recv().await {
                    Ok(f) => return Some((Ok(Event::default().data(&*f)), (hist, rx))),
                    // Drop-oldest: a page that fell behind skips the frames it missed.
                    Err(broadcast::error::RecvError::Lagged(_)) => continue,
                    Err(broadcast::error::RecvError::Closed) => return None,
                }
            }
        });
    Sse::new(stream).keep_alive(KeepAlive::default())
}
