//! The tokio shell: one UDP socket, datagrams in, datagrams out, a 50 ms timer for
//! peer timeouts, and per-session recordings.

use crate::session::{Outgoing, Session};
use protocol::{decode, encode_into, Message, Packet, Reject, RejectReason, SessionConfig};
use recorder::Recorder;
use sim::netloop::record::ServerRow;
use sim::netloop::LoopConfig;
use std::collections::{BTreeMap, HashMap};
use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;

/// Server settings.
#[derive(Debug, Clone)]
pub struct ServerOptions {
    /// The config every new session gets (the server is the source of truth).
    pub config: SessionConfig,
    /// Directory for recordings: `<out>/session-<id>/server.csv`.
    pub out: PathBuf,
    /// A started session whose peer is silent this long ends (ms).
    pub peer_timeout_ms: u64,
    /// Most sessions at once.
    pub max_sessions: usize,
}

/// Counters the server reports at exit.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ServerStats {
    /// Datagrams received.
    pub received: u64,
    /// Datagrams refused, by reason (a fixed set of names, so the map stays small
    /// whatever arrives).
    pub rejected: BTreeMap<&'static str, u64>,
    /// Sessions that ended, with their end reason text.
    pub sessions_ended: Vec<(u64, String)>,
    /// Datagrams for a session that had just ended (e.g. the peers' closing Leave);
    /// ignored, not counted as rejections.
    pub after_end: u64,
}

impl ServerStats {
    fn reject(&mut self, why: &'static str) {
        *self.rejected.entry(why).or_insert(0) += 1;
    }
}

/// Major software version a client must have.
pub const CLIENT_MAJOR: u16 = 0;

struct Live {
    session: Session,
    rec: Recorder<ServerRow>,
    sink: recorder::RowSink<ServerRow>,
}

/// The server's state between datagrams.
struct Server {
    opts: ServerOptions,
    cfg: LoopConfig,
    sessions: HashMap<u64, Live>,
    stats: ServerStats,
    out: Vec<Outgoing>,
    rows: Vec<ServerRow>,
    /// The last [`RECENTLY_ENDED`] session ids that ended.
    recently_ended: std::collections::VecDeque<u64>,
}

/// How many ended session ids the server remembers (bounded).
const RECENTLY_ENDED: usize = 64;

/// Serves on `socket` until `shutdown` resolves; flushes every recording.
pub async fn serve(
    socket: UdpSocket,
    opts: ServerOptions,
    shutdown: impl Future<Output = ()>,
) -> std::io::Result<ServerStats> {
    let cfg = protocol::convert::to_loop_config_server(&opts.config)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))?;
    let t0 = Instant::now();
    let now_ms = || t0.elapsed().as_millis() as u64;
    let mut srv = Server {
        opts,
        cfg,
        sessions: HashMap::new(),
        stats: ServerStats::default(),
        out: Vec::with_capacity(16),
        rows: Vec::with_capacity(16),
        recently_ended: std::collections::VecDeque::with_capacity(RECENTLY_ENDED),
    };
    let mut buf = vec![0u8; 2048];
    let mut tx = vec![0u8; protocol::MAX_PACKET_LEN];
    let mut timer = tokio::time::interval(Duration::from_millis(50));
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            _ = timer.tick() => {
                let now = now_ms();
                for l in srv.sessions.values_mut() {
                    l.session.on_timer(now, &mut srv.out);
                }
            }
            r = socket.recv_from(&mut buf) => match r {
                Ok((n, from)) => srv.datagram(&buf[..n], from, now_ms()),
                Err(e) => tracing::warn!("recv: {e}"),
            },
        }
        send_all(&socket, &mut srv.out, &mut tx).await;
        // Retire ended sessions: close their recordings.
        let ended: Vec<Live> = srv
            .sessions
            .extract_if(|_, l| l.session.ended().is_some())
            .map(|(_, l)| l)
            .collect();
        for l in ended {
            if srv.recently_ended.len() == RECENTLY_ENDED {
                srv.recently_ended.pop_front();
            }
            srv.recently_ended.push_back(l.session.id());
            finish(l, &mut srv.stats, &srv.opts.out);
        }
    }
    for (_, mut l) in srv.sessions.drain() {
        l.session.shutdown(&mut srv.out);
        finish(l, &mut srv.stats, &srv.opts.out);
    }
    send_all(&socket, &mut srv.out, &mut tx).await;
    Ok(srv.stats)
}

async fn send_all(socket: &UdpSocket, out: &mut Vec<Outgoing>, tx: &mut [u8]) {
    for o in out.drain(..) {
        match encode_into(&o.packet, tx) {
            Ok(len) => {
                if let Err(e) = socket.send_to(&tx[..len], o.to).await {
                    tracing::warn!("send to {}: {e}", o.to);
                }
            }
            Err(e) => tracing::error!("encode: {e}"),
        }
    }
}

/// Closes a session's recording and writes `session-<id>/session.json`: how and
/// when it ended (reason, text, VE ticks run, rows recorded and dropped).
fn finish(l: Live, stats: &mut ServerStats, out: &std::path::Path) {
    let id = l.session.id();
    let ve_ticks = l.session.next_tick();
    let (reason, text) = l
        .session
        .ended()
        .map(|e| (format!("{:?}", e.reason), e.text.clone()))
        .unwrap_or_default();
    let why = l
        .session
        .ended()
        .map(|e| format!("{:?}: {}", e.reason, e.text))
        .unwrap_or_default();
    tracing::info!("session {id} ended: {why}");
    drop(l.sink);
    let (rows, dropped) = match l.rec.close() {
        Ok(s) => {
            tracing::info!(
                "session {id}: {} rows recorded, {} dropped",
                s.rows,
                s.dropped
            );
            (s.rows, s.dropped)
        }
        Err(e) => {
            tracing::error!("session {id}: recording: {e}");
            (0, 0)
        }
    };
    let summary = serde_json::json!({
        "session_id": id,
        "end_reason": reason,
        "end_text": text,
        "ve_ticks": ve_ticks,
        "rows_recorded": rows,
        "rows_dropped": dropped,
    });
    let path = out.join(format!("session-{id}")).join("session.json");
    if let Err(e) = std::fs::write(&path, format!("{summary:#}\n")) {
        tracing::error!("write {}: {e}", path.display());
    }
    stats.sessions_ended.push((id, why));
}

impl Server {
    /// Answers `from` with a Reject and counts it.
    fn refuse(&mut self, from: SocketAddr, sid: u64, reason: RejectReason, text: String) {
        self.stats.reject(reject_name(reason));
        self.out.push(Outgoing {
            to: from,
            packet: Packet::new(
                protocol::Header {
                    sender: protocol::Sender::Server,
                    session_id: sid,
                    tick: 0,
                    seq: 0,
                    config_hash: 0,
                },
                Message::Reject(Reject { reason, text }),
            ),
        });
    }

    fn datagram(&mut self, bytes: &[u8], from: SocketAddr, now: u64) {
        self.stats.received += 1;
        match decode(bytes) {
            Ok(pkt) => self.packet(pkt, from, now),
            Err(e) => self.stats.reject(e.name()),
        }
    }

    fn packet(&mut self, pkt: Packet, from: SocketAddr, now: u64) {
        let sid = if pkt.header.session_id == 0 {
            1
        } else {
            pkt.header.session_id
        };
        if let Message::Join(j) = &pkt.message {
            self.join(sid, j, from, now);
            return;
        }
        let Some(l) = self.sessions.get_mut(&sid) else {
            if self.recently_ended.contains(&sid) {
                self.stats.after_end += 1;
            } else {
                self.stats.reject("unknown session");
            }
            return;
        };
        let expect = protocol::Expect {
            session_id: sid,
            config_hash: l.session.config_hash(),
        };
        if let Err(r) = protocol::validate(&pkt.header, pkt.kind(), &expect) {
            self.stats.reject(r.name());
            return;
        }
        let Some(slot) = pkt.header.sender.slot() else {
            self.stats.reject("sender is not a user");
            return;
        };
        if l.session.peer(slot) != Some(from) {
            self.stats.reject("source address not bound to slot");
            return;
        }
        l.session.heard(slot, now);
        match &pkt.message {
            Message::Uplink(u) => {
                l.session
                    .on_uplink(slot, pkt.header.tick, u, now, &mut self.out, &mut self.rows);
                for r in self.rows.drain(..) {
                    l.sink.push(r);
                }
            }
            Message::Leave(lv) => l.session.on_leave(slot, lv, &mut self.out),
            Message::Heartbeat => {}
            _ => self.stats.reject("unexpected message from a user"),
        }
    }

    fn join(&mut self, sid: u64, j: &protocol::Join, from: SocketAddr, now: u64) {
        // Refuse before creating anything: a bad join leaves no session or file behind.
        if j.client_version.major != CLIENT_MAJOR {
            let text = format!("client version {:?}", j.client_version);
            self.refuse(from, sid, RejectReason::BadVersion, text);
            return;
        }
        if !self.sessions.contains_key(&sid) {
            if self.sessions.len() >= self.opts.max_sessions {
                let text = "server at its session limit".to_string();
                self.refuse(from, sid, RejectReason::SessionFull, text);
                return;
            }
            let path = self
                .opts
                .out
                .join(format!("session-{sid}"))
                .join("server.csv");
            let rec = match Recorder::<ServerRow>::create(&path) {
                Ok(r) => r,
                Err(e) => {
                    tracing::error!("{e}");
                    let text = format!("server cannot record: {e}");
                    self.refuse(from, sid, RejectReason::Malformed, text);
                    return;
                }
            };
            let session = Session::new(
                sid,
                self.opts.config.clone(),
                self.cfg.clone(),
                self.opts.peer_timeout_ms,
            );
            let sink = rec.sink();
            self.sessions.insert(sid, Live { session, rec, sink });
            tracing::info!("session {sid} created");
        }
        let l = self
            .sessions
            .get_mut(&sid)
            .expect("present: checked or inserted above");
        match l
            .session
            .on_join(from, j.requested_slot, now, wall_clock_us(), &mut self.out)
        {
            Ok(s) => tracing::info!("session {sid}: {from} joined as user {}", s.index() + 1),
            Err(r) => self.refuse(from, sid, r, format!("join refused: {r:?}")),
        }
    }
}

/// The system clock in µs since the Unix epoch (0 if it is set before 1970).
fn wall_clock_us() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

/// Counter name of a reject code.
fn reject_name(r: RejectReason) -> &'static str {
    match r {
        RejectReason::ConfigMismatch => "reject: config mismatch",
        RejectReason::SlotTaken => "reject: slot taken",
        RejectReason::SessionFull => "reject: session full",
        RejectReason::BadVersion => "reject: bad version",
        RejectReason::Unauthorized => "reject: unauthorized",
        RejectReason::UnknownSession => "reject: unknown session",
        RejectReason::Malformed => "reject: malformed",
    }
}
