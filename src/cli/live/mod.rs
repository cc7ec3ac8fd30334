//! Live views on loopback (axum, server-sent events), `docs/live.md`:
//!
//! * `run --live [ADDR]` streams a running session as its clients record it: C and X
//!   of both users, the lateness histogram, the effective-delay counts, the
//!   predicted rate (and the realized one once `check` has it), watchdog and safety
//!   events ([`feed`], this module's [`start`]).
//! * `server --live ADDR` streams the server's newest active session as the server
//!   records it: V, C1 (C2 = −C1), the Y used and their effective uplink delays,
//!   watchdog degrade, stale users, VE held, the session's end and its reason, and
//!   the server's prediction ([`server_feed`], [`server_view`]).
//!
//! The 1 kHz loops are not touched: a follower thread here reads the files the
//! recorders write (whole rows, at least every 100 ms), feeds a sans-IO feed and
//! publishes one frame per 1/30 s through [`hub`]: a bounded tokio `broadcast`
//! channel that drops the oldest frames for a subscriber that falls behind (a slow
//! browser never holds back the follower, let alone a tick).

pub mod feed;
pub mod hub;
pub mod server_feed;
pub mod server_view;
pub mod tail;

use anyhow::Result;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

pub use hub::LiveView as Live;

/// Default address of `run --live` without a value.
pub const DEFAULT_ADDR: &str = "127.0.0.1:7780";

/// Starts the live view of the run recorded in `dir` on `addr` (loopback only:
/// the page has no authentication). `period_s`: the loop period T, if known;
/// `predicted_rho`: the prediction, per tick.
pub fn start(
    addr: SocketAddr,
    dir: &Path,
    period_s: Option<f64>,
    predicted_rho: Option<f64>,
) -> Result<Live> {
    let files = [dir.join("user1.csv"), dir.join("user2.csv")];
    hub::start_view(
        addr,
        hub::inline_page(include_str!("page.html")),
        "live-tail",
        move |done, publisher| follow(files, period_s, predicted_rho, done, publisher),
    )
}

/// The tailer: every 1/30 s, the rows recorded since the last frame go into the
/// feed and one frame comes out; on `done`, a last frame, then the stream closes.
fn follow(
    files: [PathBuf; 2],
    period_s: Option<f64>,
    predicted_rho: Option<f64>,
    done: mpsc::Receiver<Option<f64>>,
    publisher: hub::Publisher,
) {
    let mut n = 0;
    let mut tails = files.map(|p| {
        n += 1;
        tail::RowTail::<sim::netloop::record::UserRow>::new(p, format!("user{n}.csv"))
    });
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
            for row in t.poll() {
                f.push(i as u8 + 1, &row);
            }
        }
        match serde_json::to_string(&f.take_update(finished)) {
            Ok(j) => publisher.publish(j),
            Err(e) => tracing::warn!("live frame: {e}"),
        }
        if finished {
            break;
        }
    }
}
