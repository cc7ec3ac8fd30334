//! The tokio shell: one UDP socket, datagrams in, datagrams out, a 50 ms timer for
//! peer timeouts, and per-session recordings.

use crate::session::{Outgoing, Session};
use protocol::{decode, encode_into, Message, Packet, Reject, RejectReason, SessionConfig};
use recorder::Recorder;
use sim::netloop::record::ServerRow;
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
    /// Datagrams refused, by reason.
    pub rejected: BTreeMap<String, u64>,
    /// Sessions that ended, with their end reason text.
    pub sessions_ended: Vec<(u64, String)>,
}

/// Major software version a client must have.
pub const CLIENT_MAJOR: u16 = 0;

struct Live {
    session: Session,
    rec: Recorder<ServerRow>,
    sink: recorder::RowSink<ServerRow>,
}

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
    let mut sessions: HashMap<u64, Live> = HashMap::new();
    let mut stats = ServerStats::default();
    let mut buf = vec![0u8; 2048];
    let mut tx = vec![0u8; protocol::MAX_PACKET_LEN];
    let mut out: Vec<Outgoing> = Vec::with_capacity(16);
    let mut rows: Vec<ServerRow> = Vec::with_capacity(16);
    let mut timer = tokio::time::interval(Duration::from_millis(50));
    tokio::pin!(shutdown);
    let reject = |stats: &mut ServerStats, why: String| {
        *stats.rejected.entry(why).or_insert(0) += 1;
    };
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            _ = timer.tick() => {
                let now = now_ms();
                for l in sessions.values_mut() {
                    l.session.on_timer(now, &mut out);
                }
            }
            r = socket.recv_from(&mut buf) => {
                let (n, from) = match r {
                    Ok(v) => v,
                    Err(e) => { tracing::warn!("recv: {e}"); continue; }
                };
                stats.received += 1;
                let pkt = match decode(&buf[..n]) {
                    Ok(p) => p,
                    Err(e) => { reject(&mut stats, format!("decode: {e}")); continue; }
                };
                handle(&mut sessions, &opts, &cfg, pkt, from, now_ms(), &mut out, &mut rows, &mut stats);
                for l in sessions.values_mut() {
                    let _ = l;
                }
            }
        }
        for o in out.drain(..) {
            match encode_into(&o.packet, &mut tx) {
                Ok(len) => {
                    if let Err(e) = socket.send_to(&tx[..len], o.to).await {
                        tracing::warn!("send to {}: {e}", o.to);
                    }
                }
                Err(e) => tracing::error!("encode: {e}"),
            }
        }
        // Retire ended sessions: close their recordings.
        let done: Vec<u64> = sessions
            .iter()
            .filter(|(_, l)| l.session.ended().is_some())
            .map(|(k, _)| *k)
            .collect();
        for k in done {
            if let Some(l) = sessions.remove(&k) {
                finish(l, &mut stats);
            }
        }
    }
    for (_, mut l) in sessions.drain() {
        l.session.shutdown(&mut out);
        finish(l, &mut stats);
    }
    for o in out.drain(..) {
        if let Ok(len) = encode_into(&o.packet, &mut tx) {
            let _ = socket.send_to(&tx[..len], o.to).await;
        }
    }
    Ok(stats)
}

fn finish(l: Live, stats: &mut ServerStats) {
    let id = l.session.id();
    let why = l
        .session
        .ended()
        .map(|e| format!("{:?}: {}", e.reason, e.text))
        .unwrap_or_default();
    tracing::info!("session {id} ended: {why}");
    drop(l.sink);
    match l.rec.close() {
        Ok(s) => tracing::info!(
            "session {id}: {} rows recorded, {} dropped",
            s.rows,
            s.dropped
        ),
        Err(e) => tracing::error!("session {id}: recording: {e}"),
    }
    stats.sessions_ended.push((id, why));
}

#[allow(clippy::too_many_arguments)]
fn handle(
    sessions: &mut HashMap<u64, Live>,
    opts: &ServerOptions,
    cfg: &sim::netloop::LoopConfig,
    pkt: Packet,
    from: SocketAddr,
    now: u64,
    out: &mut Vec<Outgoing>,
    rows: &mut Vec<ServerRow>,
    stats: &mut ServerStats,
) {
    let sid = if pkt.header.session_id == 0 {
        1
    } else {
        pkt.header.session_id
    };
    let mut refuse = |out: &mut Vec<Outgoing>, reason: RejectReason, text: String| {
        *stats.rejected.entry(format!("{reason:?}")).or_insert(0) += 1;
        out.push(Outgoing {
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
    };
    if let Message::Join(j) = &pkt.message {
        if !sessions.contains_key(&sid) {
            if sessions.len() >= opts.max_sessions {
                refuse(
                    out,
                    RejectReason::SessionFull,
                    "server at its session limit".into(),
                );
                return;
            }
            let path = opts.out.join(format!("session-{sid}")).join("server.csv");
            let rec = match Recorder::<ServerRow>::create(&path) {
                Ok(r) => r,
                Err(e) => {
                    tracing::error!("{e}");
                    refuse(
                        out,
                        RejectReason::Malformed,
                        format!("server cannot record: {e}"),
                    );
                    return;
                }
            };
            let sink = rec.sink();
            sessions.insert(
                sid,
                Live {
                    session: Session::new(
                        sid,
                        opts.config.clone(),
                        cfg.clone(),
                        opts.peer_timeout_ms,
                    ),
                    rec,
                    sink,
                },
            );
            tracing::info!("session {sid} created");
        }
        let l = sessions.get_mut(&sid).expect("inserted above");
        if j.client_version.major != CLIENT_MAJOR {
            refuse(
                out,
                RejectReason::BadVersion,
                format!("client version {:?}", j.client_version),
            );
            return;
        }
        match l.session.on_join(from, j.requested_slot, now, out) {
            Ok(s) => tracing::info!("session {sid}: {from} joined as user {}", s.index() + 1),
            Err(r) => refuse(out, r, format!("join refused: {r:?}")),
        }
        return;
    }
    let Some(l) = sessions.get_mut(&sid) else {
        *stats.rejected.entry("UnknownSession".into()).or_insert(0) += 1;
        return;
    };
    let expect = protocol::Expect {
        session_id: sid,
        config_hash: l.session.config_hash(),
    };
    if let Err(r) = protocol::validate(&pkt.header, pkt.kind(), &expect) {
        *stats.rejected.entry(format!("{r}")).or_insert(0) += 1;
        return;
    }
    let Some(slot) = pkt.header.sender.slot() else {
        *stats
            .rejected
            .entry("sender is not a user".into())
            .or_insert(0) += 1;
        return;
    };
    if l.session.peer(slot) != Some(from) {
        *stats
            .rejected
            .entry("source address not bound to slot".into())
            .or_insert(0) += 1;
        return;
    }
    l.session.heard(slot, now);
    match &pkt.message {
        Message::Uplink(u) => {
            l.session
                .on_uplink(slot, pkt.header.tick, u, now, out, rows);
            for r in rows.drain(..) {
                l.sink.push(r);
            }
        }
        Message::Leave(lv) => l.session.on_leave(slot, lv, out),
        Message::Heartbeat => {}
        other => {
            *stats
                .rejected
                .entry(format!("unexpected {:?} from user", other.kind()))
                .or_insert(0) += 1;
        }
    }
}
