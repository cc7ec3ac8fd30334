//! What `run --live` and `server --live` share: a loopback-only HTTP server (axum)
//! with a page at `/` and its server-sent-event stream at `/events`, the frames kept
//! for a page that connects late, and the bounded drop-oldest tokio `broadcast`
//! channel that one follower thread publishes into. The follower reads the
//! recorder's side (files a recorder writes); the page and the follower differ per
//! command, the serving does not.

use anyhow::{bail, Context, Result};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::Html;
use axum::routing::get;
use std::net::SocketAddr;
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;
use tokio::sync::broadcast;

/// Frames a subscriber may fall behind before its oldest are dropped (≈ 2 s).
const CHANNEL_FRAMES: usize = 64;

/// Frames kept for a page that connects late (≈ 20 s at 30 frames/s).
const HISTORY_FRAMES: usize = 600;

/// `html` with uPlot (MIT, vendored from the npm package `uplot` 1.6.32) and the
/// pages' shared script inlined: the page needs no network beyond its own stream.
pub fn inline_page(html: &str) -> String {
    html.replace("/*UPLOT_CSS*/", include_str!("assets/uPlot.min.css"))
        .replace("/*UPLOT_JS*/", include_str!("assets/uPlot.iife.min.js"))
        .replace("/*COMMON_JS*/", include_str!("common.js"))
}

/// What the web handlers share: the recent frames and the live channel (None once
/// the follower is done).
struct Shared {
    history: std::collections::VecDeque<Arc<str>>,
    tx: Option<broadcast::Sender<Arc<str>>>,
}

type State = Arc<Mutex<Shared>>;

/// The follower's handle on the stream: each [`publish`](Publisher::publish) is one
/// frame for every page.
#[derive(Clone)]
pub struct Publisher {
    state: State,
}

impl Publisher {
    /// Publishes one frame to the history and the channel (never waits for a page).
    pub fn publish(&self, frame: String) {
        let frame: Arc<str> = frame.into();
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        if s.history.len() == HISTORY_FRAMES {
            s.history.pop_front();
        }
        s.history.push_back(frame.clone());
        if let Some(tx) = &s.tx {
            // An error only means no page is subscribed right now.
            let _ = tx.send(frame);
        }
    }

    /// Ends the stream: subscribed pages get the frames sent so far, then the end.
    pub fn close(&self) {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).tx = None;
    }
}

/// A running live view. Dropping it stops it; [`LiveView::finish`] first tells the
/// follower to publish its last frame.
pub struct LiveView {
    addr: SocketAddr,
    done_tx: Option<mpsc::Sender<Option<f64>>>,
    follower: Option<std::thread::JoinHandle<()>>,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    server: Option<std::thread::JoinHandle<()>>,
}

impl LiveView {
    /// The address it serves on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Tells the follower the run is over (with the realized ρ per tick, if known),
    /// lets it publish its last frame, then stops serving. Pages keep what they show.
    pub fn finish(mut self, realized_rho: Option<f64>) {
        if let Some(tx) = self.done_tx.take() {
            let _ = tx.send(realized_rho);
        }
        self.stop();
    }

    fn stop(&mut self) {
        self.done_tx = None; // a follower still running sees the hang-up and stops
        if let Some(t) = self.follower.take() {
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

impl Drop for LiveView {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Binds `addr` (loopback only: the page has no authentication), serves `page` and
/// the stream, and runs `follow` on a thread named `name`. `follow` gets the done
/// channel ([`LiveView::finish`]'s value; a hang-up also means done) and the
/// [`Publisher`]; the stream ends when it returns.
pub fn start_view<F>(addr: SocketAddr, page: String, name: &str, follow: F) -> Result<LiveView>
where
    F: FnOnce(mpsc::Receiver<Option<f64>>, Publisher) + Send + 'static,
{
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
    let publisher = Publisher {
        state: state.clone(),
    };
    let follower = std::thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            follow(done_rx, publisher.clone());
            publisher.close();
        })?;
    let (shutdown, shutdown_rx) = tokio::sync::oneshot::channel::<()>();
    let server = std::thread::Builder::new()
        .name("live-http".into())
        .spawn(move || {
            if let Err(e) = serve(listener, page, state, shutdown_rx) {
                tracing::warn!("live view: {e:#}");
            }
        })?;
    Ok(LiveView {
        addr,
        done_tx: Some(done_tx),
        follower: Some(follower),
        shutdown: Some(shutdown),
        server: Some(server),
    })
}

/// The HTTP side: `/` the page, `/events` the SSE stream (history first, then live).
fn serve(
    listener: std::net::TcpListener,
    html: String,
    state: State,
    shutdown: tokio::sync::oneshot::Receiver<()>,
) -> Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::from_std(listener)?;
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
