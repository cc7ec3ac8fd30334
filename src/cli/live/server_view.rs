//! `server --live ADDR`: the follower that streams a running server's sessions from
//! its recording directory (`<out>/session-<id>/server.csv`, written by the server's
//! recorder thread; `session.json` appears when the session has ended, after the CSV
//! is closed). It follows one session at a time: the newest one that appeared while
//! the view runs (or was still running when it started), to its end and its reason,
//! then the next newest. Sessions that had ended before the view started are not
//! shown.

use super::hub::{self, Publisher};
use super::server_feed::ServerFeed;
use super::tail::RowTail;
use anyhow::Result;
use std::collections::HashSet;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

/// What the server's view needs to know about the loop it hosts.
#[derive(Debug, Clone)]
pub struct Hosted {
    /// Loop period T, s.
    pub period_s: f64,
    /// Predicted ρ per tick on the first active axis.
    pub predicted_rho: Option<f64>,
    /// The stability note (as every `session.json` records it).
    pub stability: String,
}

/// Starts the live view of the server recording into `out` on `addr` (loopback
/// only).
pub fn start(addr: SocketAddr, out: &Path, hosted: Hosted) -> Result<hub::LiveView> {
    let out = out.to_path_buf();
    // Sessions that are over already (an earlier server's) are not followed.
    let mut old = HashSet::new();
    for d in session_dirs(&out) {
        if d.join("session.json").exists() {
            old.insert(d);
        }
    }
    hub::start_view(
        addr,
        hub::inline_page(include_str!("server_page.html")),
        "live-server",
        move |done, publisher| follow(out, old, hosted, done, publisher),
    )
}

/// The session directories under `out`, newest first (by modification time, then
/// name).
fn session_dirs(out: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(out) else {
        return Vec::new();
    };
    let mut v: Vec<(std::time::SystemTime, PathBuf)> = rd
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("session-"))
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .map(|e| {
            let t = e
                .metadata()
                .and_then(|m| m.modified())
                .unwrap_or(std::time::UNIX_EPOCH);
            (t, e.path())
        })
        .collect();
    v.sort_by(|a, b| b.cmp(a));
    v.into_iter().map(|(_, p)| p).collect()
}

/// The session being followed.
struct Current {
    dir: PathBuf,
    tail: RowTail<sim::netloop::record::ServerRow>,
}

fn follow(
    out: PathBuf,
    mut seen: HashSet<PathBuf>,
    hosted: Hosted,
    done: mpsc::Receiver<Option<f64>>,
    publisher: Publisher,
) {
    let mut f = ServerFeed::new(hosted.period_s, hosted.predicted_rho, hosted.stability);
    let frame = Duration::from_secs_f64(1.0 / super::feed::FRAME_HZ);
    let mut current: Option<Current> = None;
    loop {
        let finished = !matches!(
            done.recv_timeout(frame),
            Err(mpsc::RecvTimeoutError::Timeout)
        );
        if current.is_none() {
            if let Some(d) = session_dirs(&out).into_iter().find(|d| !seen.contains(d)) {
                seen.insert(d.clone());
                let name = d
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                f.begin_session(&name);
                current = Some(Current {
                    tail: RowTail::new(d.join("server.csv"), format!("{}/server.csv", d.display())),
                    dir: d,
                });
            }
        }
        if let Some(c) = &mut current {
            // session.json is written after the CSV is closed: once it is there, the
            // poll after it reads the session's last rows.
            let ended = read_end(&c.dir);
            for row in c.tail.poll() {
                f.push(&row);
            }
            if let Some((reason, text)) = ended {
                f.end_session(&reason, &text);
                current = None;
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

/// A session's end from its `session.json`: (end reason, end text), None while it
/// runs (or while the file is being written: it is read again at the next frame).
fn read_end(dir: &Path) -> Option<(String, String)> {
    let text = std::fs::read_to_string(dir.join("session.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let s = |k: &str| v[k].as_str().unwrap_or("").to_string();
    Some((s("end_reason"), s("end_text")))
}
