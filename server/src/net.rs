//! The tokio shell: one UDP socket, datagrams in, datagrams out, a 50 ms timer for
//! peer timeouts, and per-session recordings.

use crate::auth_gate::{Admit, Gate, SlotAuth};
use crate::ended::{EndedSession, EndedSessions, EndedSlot, JoinIdentity, Retransmitted};
use crate::session::{Outgoing, Session};
use crate::verify::{AddressCheck, RETRY_SENT};
use protocol::{decode, encode_into, Message, Packet, Reject, RejectReason, SessionConfig};
use recorder::{InlineRecorder, WriterPool};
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
    /// Most sessions at once (a Join beyond it is refused SessionFull).
    pub max_sessions: usize,
    /// A session that has not started (both users joined) this long after it was
    /// created ends (ms).
    pub join_timeout_ms: u64,
    /// Session secret: with it every datagram is authenticated (`docs/wire.md`,
    /// "Authentication"); without it the server runs unauthenticated.
    pub secret: Option<protocol::auth::Secret>,
    /// Watchdog: a real-time session whose user is silent this long is degraded and
    /// the other user's downlinks are withheld (ms).
    pub watchdog_ms: f64,
    /// The stability guard's note on the config (prediction, and whether it was
    /// hosted with `--allow-unstable`), recorded in every `session.json`.
    pub stability: String,
    /// Host a coupling stiffer than a joining device's stable maximum
    /// (`--allow-unstable`; [`crate::device_check`]).
    pub allow_unstable: bool,
    /// Lockstep force-path delay lines (issue #14): uplink `u_i` and downlink `w_i`
    /// per user, ticks (`[[0, 0], [0, 0]]`: none). Recorded in every `session.json`.
    pub force_path_ticks: [[usize; 2]; 2],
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
    /// Slots moved to a new source address by an authenticated packet (NAT rebinding).
    pub rebinds: u64,
    /// Joins taken as retransmissions of the Join of a session that had ended
    /// ([`crate::ended`]): answered with its Leave again or absorbed, no session opened.
    pub join_retransmissions: u64,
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
    /// The session's `server.csv`, formatted on this loop and written by the
    /// server's one [`WriterPool`] thread (no thread per session).
    rec: InlineRecorder<ServerRow>,
    /// Keys and replay windows of the two slots (authenticated mode).
    auth: [Option<SlotAuth>; 2],
    /// This session's recording directory ([`session_dir`]).
    dir: std::path::PathBuf,
    /// The identity of the Join each slot was last welcomed with ([`crate::ended`]).
    joins: [Option<JoinIdentity>; 2],
}

/// A fresh recording directory for session `sid` under `out`: `session-<sid>`, or,
/// when an earlier session with the same id already recorded there (the server runs
/// on and a client reuses the id), `session-<sid>.2`, `.3`, … — a recording is never
/// overwritten.
pub fn session_dir(out: &std::path::Path, sid: u64) -> std::path::PathBuf {
    let first = out.join(format!("session-{sid}"));
    if !first.exists() {
        return first;
    }
    (2u64..)
        .map(|k| out.join(format!("session-{sid}.{k}")))
        .find(|p| !p.exists())
        .unwrap_or(first)
}

/// The server's state between datagrams.
struct Server {
    opts: ServerOptions,
    cfg: LoopConfig,
    sessions: HashMap<u64, Live>,
    stats: ServerStats,
    out: Vec<Outgoing>,
    rows: Vec<ServerRow>,
    /// The newest sessions that ended: a late datagram for one counts as after its
    /// end, and a retransmitted Join of one is answered with its Leave again
    /// ([`crate::ended`]).
    ended: EndedSessions,
    /// Authenticated mode: the secret's gate.
    gate: Option<Gate>,
    /// Sealed Rejects (authenticated mode), sent after `out`.
    raw: Vec<(SocketAddr, Vec<u8>)>,
    /// Unauthenticated Rejects still allowed until the next timer tick (no reflection
    /// flood from spoofed Joins).
    plain_reject_budget: u32,
    /// The session the last datagram was for: the only one it can have ended, so
    /// only it is checked after a datagram (all of them after a timer tick).
    touched: Option<u64>,
    /// (session id, client nonce) of every authenticated Join of a session that
    /// ended, newest [`SPENT_JOINS`] of them: a captured Join replayed after its
    /// session ended must not create the session again.
    spent: SpentJoins,
    /// The one thread that writes every session's recording.
    pool: WriterPool,
    /// The cookie key: a Join is answered (beyond a Retry) only from a verified
    /// address ([`crate::verify`]).
    addresses: AddressCheck,
}

/// How many (session id, client nonce) pairs of ended sessions the server remembers.
/// Bounded (24 B each, 384 KiB in all); a Join older than that many ended slots could
/// be replayed again, which an attacker can only force by ending 16 384 authenticated
/// slots, i.e. with the secret.
const SPENT_JOINS: usize = 16_384;

/// Counter name: an authenticated Join whose (session id, nonce) belongs to a session
/// that already ended; dropped without an answer.
pub const REPLAYED_JOIN: &str = "auth: replayed join";

/// Counter name: an uplink whose tick lies outside the allowed window (ahead of the
/// server's clock in real time, too far ahead of the VE in lockstep).
pub const TICK_OUT_OF_WINDOW: &str = "uplink tick out of window";

/// Real time: how far (ms) an uplink's tick may be ahead of the server's own clock
/// (the millisecond resolution of the server's clock, and the offset between the
/// clocks of hosts synchronised by NTP, which is typically a few ms).
const CLOCK_SLACK_MS: f64 = 20.0;

/// A bounded FIFO set of spent (session id, client nonce) pairs.
#[derive(Debug, Default)]
struct SpentJoins {
    set: std::collections::HashSet<(u64, protocol::auth::Nonce)>,
    order: std::collections::VecDeque<(u64, protocol::auth::Nonce)>,
}

impl SpentJoins {
    fn insert(&mut self, key: (u64, protocol::auth::Nonce)) {
        if !self.set.insert(key) {
            return;
        }
        if self.order.len() == SPENT_JOINS {
            if let Some(old) = self.order.pop_front() {
                self.set.remove(&old);
            }
        }
        self.order.push_back(key);
    }

    fn contains(&self, key: &(u64, protocol::auth::Nonce)) -> bool {
        self.set.contains(key)
    }
}

/// Counter name: a Reject to an unverified address not sent because the budget
/// (`PLAIN_REJECTS_PER_TICK`: 20 per 50 ms timer tick) was spent.
pub const REJECT_NOT_SENT: &str = "reject not sent (rate limit)";

/// Unauthenticated Rejects allowed per 50 ms timer tick.
const PLAIN_REJECTS_PER_TICK: u32 = 20;

/// Room after a packet for the trailer of an authenticated datagram (server nonce +
/// tag).
const TRAILER_MAX: usize = protocol::auth::NONCE_LEN + protocol::auth::TAG_LEN;

/// What the server loop needs from a transport: addressed datagrams in and out. Raw
/// UDP is one; QUIC DATAGRAM frames, one connection per peer, are the other
/// ([`crate::quic`]), so the sans-IO [`Session`] and the authentication gate serve
/// both unchanged.
pub(crate) trait Datagrams {
    /// The next datagram and its peer (cancel safe: used in `select!`).
    async fn recv_dgram(&mut self, buf: &mut [u8]) -> std::io::Result<(usize, SocketAddr)>;
    /// Sends one datagram to `to` (best effort, like UDP).
    async fn send_dgram(&self, bytes: &[u8], to: SocketAddr) -> std::io::Result<()>;
}

impl Datagrams for UdpSocket {
    async fn recv_dgram(&mut self, buf: &mut [u8]) -> std::io::Result<(usize, SocketAddr)> {
        self.recv_from(buf).await
    }
    async fn send_dgram(&self, bytes: &[u8], to: SocketAddr) -> std::io::Result<()> {
        self.send_to(bytes, to).await.map(|_| ())
    }
}

/// Serves on `socket` until `shutdown` resolves; flushes every recording.
pub async fn serve(
    mut socket: UdpSocket,
    opts: ServerOptions,
    shutdown: impl Future<Output = ()>,
) -> std::io::Result<ServerStats> {
    serve_on(&mut socket, opts, shutdown).await
}

/// The server loop over any [`Datagrams`] transport.
pub(crate) async fn serve_on<D: Datagrams>(
    socket: &mut D,
    opts: ServerOptions,
    shutdown: impl Future<Output = ()>,
) -> std::io::Result<ServerStats> {
    let mut srv = Server::new(opts)?;
    let t0 = Instant::now();
    let now_ms = || t0.elapsed().as_millis() as u64;
    let mut buf = vec![0u8; 2048];
    let mut tx = vec![0u8; protocol::MAX_PACKET_LEN + TRAILER_MAX];
    let mut timer = tokio::time::interval(Duration::from_millis(50));
    tokio::pin!(shutdown);
    loop {
        let mut sweep_all = false;
        tokio::select! {
            _ = &mut shutdown => break,
            _ = timer.tick() => {
                srv.on_timer(now_ms());
                sweep_all = true;
            }
            r = socket.recv_dgram(&mut buf) => match r {
                Ok((n, from)) => srv.datagram(&buf[..n], from, now_ms()),
                Err(e) => tracing::warn!("recv: {e}"),
            },
        }
        send_all(&*socket, &mut srv.out, &mut tx, &srv.gate, &srv.sessions).await;
        for (to, bytes) in srv.raw.drain(..) {
            let _ = socket.send_dgram(&bytes, to).await;
        }
        srv.retire(sweep_all, now_ms());
    }
    // Tell every user first, while the sessions (and so their keys) still exist: a
    // Shutdown sealed after the sessions were drained would have no key to be sealed
    // with and would never be sent.
    for l in srv.sessions.values_mut() {
        l.session.shutdown(&mut srv.out);
    }
    send_all(&*socket, &mut srv.out, &mut tx, &srv.gate, &srv.sessions).await;
    for (_, l) in srv.sessions.drain() {
        finish(l, &mut srv.stats, &srv.opts.stability);
    }
    Ok(srv.stats)
}

async fn send_all<D: Datagrams>(
    socket: &D,
    out: &mut Vec<Outgoing>,
    tx: &mut [u8],
    gate: &Option<Gate>,
    sessions: &HashMap<u64, Live>,
) {
    for o in out.drain(..) {
        match encode_into(&o.packet, tx) {
            Ok(len) => {
                let Some(len) = seal_outgoing(&o, tx, len, gate, sessions) else {
                    tracing::warn!("no keys to seal a packet to {}; not sent", o.to);
                    continue;
                };
                if let Err(e) = socket.send_dgram(&tx[..len], o.to).await {
                    tracing::warn!("send to {}: {e}", o.to);
                }
            }
            Err(e) => tracing::error!("encode: {e}"),
        }
    }
}

/// In authenticated mode, appends the trailer to the encoded packet in `tx[..len]`:
/// a Welcome gets the server nonce and the handshake tag, everything else the tag
/// under the slot's server → client key. `None` when the slot has no keys.
fn seal_outgoing(
    o: &Outgoing,
    tx: &mut [u8],
    len: usize,
    gate: &Option<Gate>,
    sessions: &HashMap<u64, Live>,
) -> Option<usize> {
    let Some(gate) = gate else { return Some(len) };
    let l = sessions.get(&o.packet.header.session_id)?;
    let slot = [protocol::Slot::One, protocol::Slot::Two]
        .into_iter()
        .find(|&s| l.session.peer(s) == Some(o.to))?;
    let a = l.auth[slot.index()].as_ref()?;
    match o.packet.message {
        Message::Welcome(_) => gate.seal_welcome(a, tx, len),
        _ => a.seal_down(tx, len),
    }
}

/// Closes a session's recording and writes `session-<id>/session.json`: how and
/// when it ended (reason, text, VE ticks run, rows recorded and dropped).
fn finish(l: Live, stats: &mut ServerStats, stability: &str) {
    let id = l.session.id();
    let ve_ticks = l.session.next_tick();
    let resent = l.session.resent();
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
        "downlinks_resent": resent,
        "stability": stability,
        "rows_recorded": rows,
        "rows_dropped": dropped,
        "watchdog_transitions": l.session.watchdog_transitions(),
        "force_path": {
            "uplink_ticks": l.session.force_path_ticks().0,
            "downlink_ticks": l.session.force_path_ticks().1,
        },
    });
    // Written whole, then renamed into place: `session.json` is the sign that the
    // session's recording is finished (`run --server-out` and the tests wait for it),
    // so it must never be seen half written.
    let path = l.dir.join("session.json");
    let part = l.dir.join("session.json.part");
    if let Err(e) =
        std::fs::write(&part, format!("{summary:#}\n")).and_then(|()| std::fs::rename(&part, &path))
    {
        tracing::error!("write {}: {e}", path.display());
    }
    stats.sessions_ended.push((id, why));
}

impl Server {
    /// A server with no sessions yet, for `opts` (its config is checked here).
    fn new(opts: ServerOptions) -> std::io::Result<Server> {
        let mut cfg = protocol::convert::to_loop_config_server(&opts.config)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))?;
        [cfg.uplink, cfg.downlink] = opts.force_path_ticks;
        let bad = |e: String| std::io::Error::new(std::io::ErrorKind::InvalidInput, e);
        cfg.validate().map_err(|e| bad(e.to_string()))?;
        if cfg.has_force_path_delay() && opts.config.timing != protocol::TimingMode::Lockstep {
            return Err(bad(
                "server-side uplink/downlink delay lines are a lockstep experiment; in real \
                 time the network's own delay is the force path (--netem-up/--netem-down)"
                    .into(),
            ));
        }
        let gate = opts.secret.clone().map(Gate::new);
        if gate.is_none() {
            tracing::warn!(
                "NO SESSION SECRET: the server runs UNAUTHENTICATED; anyone who can reach it \
                 can join and inject forces (set --secret, --secret-file or HAPTICNET_SECRET)"
            );
        }
        Ok(Server {
            opts,
            cfg,
            sessions: HashMap::new(),
            stats: ServerStats::default(),
            out: Vec::with_capacity(16),
            rows: Vec::with_capacity(16),
            ended: EndedSessions::default(),
            gate,
            raw: Vec::new(),
            plain_reject_budget: PLAIN_REJECTS_PER_TICK,
            touched: None,
            spent: SpentJoins::default(),
            pool: WriterPool::new()?,
            addresses: AddressCheck::random()?,
        })
    }

    /// The 50 ms timer at server time `now`: peer and join timeouts of every session,
    /// and a fresh budget of unauthenticated Rejects.
    fn on_timer(&mut self, now: u64) {
        self.plain_reject_budget = PLAIN_REJECTS_PER_TICK;
        for l in self.sessions.values_mut() {
            l.session.on_timer(now, &mut self.out);
        }
    }

    /// Retires ended sessions at `now` (after their last packets were sent): closes
    /// their recordings, spends their Joins' nonces and remembers them
    /// ([`crate::ended`]). After a datagram only the session it was for is looked at
    /// (a datagram can only have ended its own session, so the per-datagram cost does
    /// not grow with the number of sessions); after a timer tick (`sweep_all`), all.
    fn retire(&mut self, sweep_all: bool, now: u64) {
        let touched = self.touched.take();
        let ended: Vec<Live> = if sweep_all {
            self.sessions
                .extract_if(|_, l| l.session.ended().is_some())
                .map(|(_, l)| l)
                .collect()
        } else {
            touched
                .filter(|sid| {
                    self.sessions
                        .get(sid)
                        .is_some_and(|l| l.session.ended().is_some())
                })
                .and_then(|sid| self.sessions.remove(&sid))
                .into_iter()
                .collect()
        };
        for mut l in ended {
            let id = l.session.id();
            for a in l.auth.iter().flatten() {
                self.spent.insert((id, a.nonce_c));
            }
            let slots = [protocol::Slot::One, protocol::Slot::Two].map(|s| {
                let i = s.index();
                Some(EndedSlot {
                    addr: l.session.peer(s)?,
                    join: l.joins[i]?,
                    leave: l.session.leave_sent(s).cloned(),
                    auth: l.auth[i].take(),
                })
            });
            self.ended.push(EndedSession {
                id,
                ended_ms: now,
                seq: l.session.last_seq(),
                slots,
            });
            finish(l, &mut self.stats, &self.opts.stability);
        }
    }

    /// Answers a Join that is a retransmission of the Join of a session that ended
    /// (the rule in [`crate::ended`]): with that session's Leave again, or nothing.
    /// False when the Join is not one (it is a new Join).
    fn answer_retransmission(
        &mut self,
        sid: u64,
        from: SocketAddr,
        id: &JoinIdentity,
        now: u64,
    ) -> bool {
        let Some(r) = self.ended.retransmission(sid, from, id, now) else {
            return false;
        };
        self.stats.join_retransmissions += 1;
        self.stats.after_end += 1;
        let Retransmitted::Answer { leave, auth } = r else {
            return true;
        };
        // Out of the same budget as unverified Rejects, also with a secret: the same
        // bytes may be a captured Join replayed from the client's address, and the
        // server must not answer a flood of them one for one.
        if self.plain_reject_budget == 0 {
            self.stats.reject(REJECT_NOT_SENT);
            return true;
        }
        self.plain_reject_budget -= 1;
        let mut buf = vec![0u8; protocol::MAX_PACKET_LEN + TRAILER_MAX];
        let Ok(len) = encode_into(&leave, &mut buf) else {
            return true;
        };
        let len = match (&self.gate, auth) {
            (Some(_), Some(a)) => a.seal_down(&mut buf, len),
            (Some(_), None) => None,
            (None, _) => Some(len),
        };
        if let Some(len) = len {
            buf.truncate(len);
            self.raw.push((from, buf));
        }
        true
    }

    /// Answers `from` with a Reject and counts it. In authenticated mode the Reject
    /// is sealed with the handshake key bound to `nonce_c` (the nonce of the verified Join it answers),
    /// or sent unauthenticated, within a small budget, when there is none.
    fn refuse_bound(
        &mut self,
        from: SocketAddr,
        sid: u64,
        reason: RejectReason,
        text: String,
        nonce_c: Option<protocol::auth::Nonce>,
    ) {
        self.refuse_as(reject_name(reason), from, sid, reason, text, nonce_c);
    }

    /// [`Server::refuse_bound`], counting the refused Join once under `why` (an
    /// authentication failure counts as its `auth:` cause, not also as the Reject it
    /// draws: a bad Join used to be counted under two names).
    fn refuse_as(
        &mut self,
        why: &'static str,
        from: SocketAddr,
        sid: u64,
        reason: RejectReason,
        text: String,
        nonce_c: Option<protocol::auth::Nonce>,
    ) {
        self.stats.reject(why);
        let packet = Packet::new(
            protocol::Header {
                sender: protocol::Sender::Server,
                session_id: sid,
                tick: 0,
                seq: 0,
                config_hash: 0,
            },
            Message::Reject(Reject { reason, text }),
        );
        // A Reject to an address nobody verified (every Reject without a secret, and
        // with one every Reject not bound to a verified Join) comes out of a small
        // budget per timer tick: spoofed Joins must not turn the server into a
        // reflector.
        if nonce_c.is_none() {
            if self.plain_reject_budget == 0 {
                self.stats.reject(REJECT_NOT_SENT);
                return;
            }
            self.plain_reject_budget -= 1;
        }
        let Some(gate) = &self.gate else {
            self.out.push(Outgoing { to: from, packet });
            return;
        };
        let mut buf = vec![0u8; protocol::MAX_PACKET_LEN + TRAILER_MAX];
        let Ok(len) = encode_into(&packet, &mut buf) else {
            return;
        };
        let len = match &nonce_c {
            Some(n) => gate.seal_reject(n, &mut buf, len),
            None => Some(len),
        };
        if let Some(len) = len {
            buf.truncate(len);
            self.raw.push((from, buf));
        }
    }

    /// True when the cookie at the end of a Join's `token` verifies for `from`;
    /// otherwise queues a Retry with a fresh cookie (for session `sid`) and counts it.
    fn address_verified(
        &mut self,
        token: &[u8],
        prefix_len: usize,
        from: SocketAddr,
        now: u64,
        sid: u64,
    ) -> bool {
        match self.addresses.check(token, prefix_len, from, now, sid) {
            Ok(_) => true,
            Err(retry) => {
                self.stats.reject(RETRY_SENT);
                self.raw.push((from, retry));
                false
            }
        }
    }

    fn datagram(&mut self, bytes: &[u8], from: SocketAddr, now: u64) {
        self.stats.received += 1;
        if self.gate.is_some() {
            let sealed = protocol::auth::split_tag(bytes)
                .map_err(|e| e.name())
                .and_then(|(covered, tag)| match decode(covered) {
                    Ok(p) => Ok((p, covered, tag)),
                    Err(e) => Err(e.name()),
                });
            match sealed {
                Ok((pkt, covered, tag)) => self.packet(pkt, from, now, Some((covered, tag))),
                // An untagged Join (a client without the secret) is told so.
                Err(why) => match decode(bytes) {
                    Ok(
                        p @ Packet {
                            message: Message::Join(_),
                            ..
                        },
                    ) => {
                        // Not even told "wrong secret" before its address is verified.
                        let Message::Join(j) = &p.message else {
                            return;
                        };
                        if !self.address_verified(&j.token, 0, from, now, p.header.session_id) {
                            return;
                        }
                        let text = "this server requires the session secret".into();
                        let sid = p.header.session_id;
                        let why = crate::auth_gate::BAD_JOIN;
                        self.refuse_as(why, from, sid, RejectReason::Unauthorized, text, None);
                    }
                    _ => self.stats.reject(why),
                },
            }
            return;
        }
        match decode(bytes) {
            Ok(pkt) => self.packet(pkt, from, now, None),
            Err(e) => self.stats.reject(e.name()),
        }
    }

    /// `auth`: in authenticated mode, the bytes the tag covers and the tag.
    fn packet(
        &mut self,
        pkt: Packet,
        from: SocketAddr,
        now: u64,
        auth: Option<(&[u8], &[u8; protocol::auth::TAG_LEN])>,
    ) {
        let sid = if pkt.header.session_id == 0 {
            1
        } else {
            pkt.header.session_id
        };
        self.touched = Some(sid);
        if let Message::Join(j) = &pkt.message {
            // The cookie comes first: until the address is verified the only answer
            // is a Retry, no larger than the Join (`crate::verify`).
            let prefix = if auth.is_some() {
                protocol::auth::NONCE_LEN
            } else {
                0
            };
            if !self.address_verified(&j.token, prefix, from, now, pkt.header.session_id) {
                return;
            }
            let mut nonce_c = None;
            if let (Some(gate), Some((covered, tag))) = (&self.gate, auth) {
                let nonce_part = protocol::cookie::split_token(&j.token, prefix).0;
                match gate.open_join(covered, tag, nonce_part) {
                    Ok(n) => nonce_c = Some(n),
                    Err(why) => {
                        let text = "join not authenticated (wrong or missing secret)".into();
                        self.refuse_as(why, from, sid, RejectReason::Unauthorized, text, None);
                        return;
                    }
                }
            }
            // The header rules of docs/wire.md hold for a Join too: sender 1 or 2 (never
            // the server's 0), and a config hash of 0 or this server's config's hash.
            // Neither was checked before: a Join from sender 0 took a slot, and one
            // expecting another config was welcomed into this one.
            let expect = protocol::Expect {
                session_id: sid,
                config_hash: protocol::config_hash(&self.opts.config),
            };
            if let Err(r) = protocol::validate(&pkt.header, pkt.kind(), &expect) {
                let text = format!("join refused: {r}");
                self.refuse_bound(from, sid, r.reject_reason(), text, nonce_c);
                return;
            }
            let id = JoinIdentity::of(&pkt.header, j, nonce_c);
            self.join(sid, j, from, now, nonce_c, id);
            return;
        }
        let Some(l) = self.sessions.get_mut(&sid) else {
            if self.ended.contains(sid) {
                self.stats.after_end += 1;
            } else {
                self.stats.reject("unknown session");
            }
            return;
        };
        let Some(slot) = pkt.header.sender.slot() else {
            self.stats.reject("sender is not a user");
            return;
        };
        if let Some((covered, tag)) = auth {
            // Authenticated mode: tag, replay window, source address (module docs of
            // `auth_gate`), before anything else looks at the packet.
            let Some(a) = l.auth[slot.index()].as_mut() else {
                self.stats.reject(crate::auth_gate::NO_KEYS);
                return;
            };
            let bound = l.session.peer(slot) == Some(from);
            match a.admit(covered, tag, pkt.header.seq, from, bound) {
                Ok(Admit::Bound) | Ok(Admit::Candidate) => {}
                Ok(Admit::Rebind) => {
                    tracing::info!("session {sid}: user {} rebound to {from}", slot.code());
                    l.session.rebind(slot, from);
                    self.stats.rebinds += 1;
                }
                Err(why) => {
                    self.stats.reject(why);
                    return;
                }
            }
        } else if l.session.peer(slot) != Some(from) {
            self.stats.reject("source address not bound to slot");
            return;
        }
        let expect = protocol::Expect {
            session_id: sid,
            config_hash: l.session.config_hash(),
        };
        if let Err(r) = protocol::validate(&pkt.header, pkt.kind(), &expect) {
            self.stats.reject(r.name());
            return;
        }
        l.session.heard(slot, now);
        match &pkt.message {
            Message::Uplink(u) => {
                let refused = l.session.ticks_refused();
                l.session
                    .on_uplink(slot, pkt.header.tick, u, now, &mut self.out, &mut self.rows);
                if l.session.ticks_refused() != refused {
                    self.stats.reject(TICK_OUT_OF_WINDOW);
                }
                for r in self.rows.drain(..) {
                    l.rec.push(r);
                }
            }
            Message::Leave(lv) => {
                l.session.on_leave(slot, lv, &mut self.out, &mut self.rows);
                for r in self.rows.drain(..) {
                    l.rec.push(r);
                }
            }
            Message::Heartbeat => {}
            _ => self.stats.reject("unexpected message from a user"),
        }
    }

    /// `nonce_c`: the client nonce of a verified Join (authenticated mode); `id` the
    /// Join's identity ([`crate::ended`]).
    fn join(
        &mut self,
        sid: u64,
        j: &protocol::Join,
        from: SocketAddr,
        now: u64,
        nonce_c: Option<protocol::auth::Nonce>,
        id: JoinIdentity,
    ) {
        // A Join in flight when its session ended is answered with that session's
        // Leave, before it can open a second session under the same id.
        if self.answer_retransmission(sid, from, &id, now) {
            return;
        }
        // Refuse before creating anything: a bad join leaves no session or file behind.
        if nonce_c.is_some_and(|n| self.spent.contains(&(sid, n))) {
            self.stats.reject(REPLAYED_JOIN);
            return;
        }
        if j.client_version.major != CLIENT_MAJOR {
            let text = format!("client version {:?}", j.client_version);
            self.refuse_bound(from, sid, RejectReason::BadVersion, text, nonce_c);
            return;
        }
        let caps = crate::device_check::device_refusal(
            &self.cfg,
            j.requested_slot,
            &j.device,
            self.opts.allow_unstable,
        );
        if let Some(text) = caps {
            tracing::warn!("join refused: {text}");
            self.refuse_bound(from, sid, RejectReason::DeviceLimit, text, nonce_c);
            return;
        }
        if !self.sessions.contains_key(&sid) {
            if self.sessions.len() >= self.opts.max_sessions {
                let text = "server at its session limit".to_string();
                self.refuse_bound(from, sid, RejectReason::SessionFull, text, nonce_c);
                return;
            }
            let dir = session_dir(&self.opts.out, sid);
            let path = dir.join("server.csv");
            let rec = match InlineRecorder::<ServerRow>::create(&path, &self.pool, self.cfg.axes) {
                Ok(r) => r,
                Err(e) => {
                    tracing::error!("{e}");
                    let text = format!("server cannot record: {e}");
                    self.refuse_bound(from, sid, RejectReason::Malformed, text, nonce_c);
                    return;
                }
            };
            let mut session = Session::new(
                sid,
                self.opts.config.clone(),
                self.cfg.clone(),
                self.opts.peer_timeout_ms,
            );
            session.set_join_timeout(now, self.opts.join_timeout_ms);
            session.set_tick_clock(
                sim::netloop::watchdog::WatchdogConfig::ticks_for_ms(
                    self.opts.config.period_s,
                    CLOCK_SLACK_MS,
                )
                .max(2),
            );
            session.set_watchdog_ticks(sim::netloop::watchdog::WatchdogConfig::ticks_for_ms(
                self.opts.config.period_s,
                self.opts.watchdog_ms,
            ));
            self.sessions.insert(
                sid,
                Live {
                    session,
                    rec,
                    auth: [None, None],
                    dir,
                    joins: [None, None],
                },
            );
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
            Ok(s) => {
                l.joins[s.index()] = Some(id);
                if let (Some(gate), Some(nc)) = (&self.gate, nonce_c) {
                    // A repeated Join (same nonce) keeps its keys; a new nonce re-keys.
                    let a = &mut l.auth[s.index()];
                    if a.as_ref().is_none_or(|a| a.nonce_c != nc) {
                        let mut ns = [0u8; protocol::auth::NONCE_LEN];
                        if let Err(e) = getrandom::fill(&mut ns) {
                            tracing::error!("no randomness for the server nonce: {e}");
                            return;
                        }
                        *a = Some(gate.slot_auth(nc, ns, sid, s));
                    }
                }
                tracing::info!("session {sid}: {from} joined as user {}", s.index() + 1)
            }
            Err(r) => self.refuse_bound(from, sid, r, format!("join refused: {r:?}"), nonce_c),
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
        RejectReason::DeviceLimit => "reject: device limit",
    }
}

#[cfg(test)]
#[path = "net_test_options.rs"]
mod test_options;

#[cfg(test)]
#[path = "net_join_tests.rs"]
mod join_tests;

#[cfg(test)]
#[path = "net_hostile_tests.rs"]
mod hostile_tests;

#[cfg(test)]
mod tests {
    use super::{session_dir, SpentJoins, SPENT_JOINS};

    #[test]
    fn spent_joins_remember_the_newest_pairs_only() {
        let mut s = SpentJoins::default();
        s.insert((1, [7; 16]));
        assert!(s.contains(&(1, [7; 16])));
        assert!(!s.contains(&(1, [8; 16])), "another nonce is a fresh Join");
        assert!(
            !s.contains(&(2, [7; 16])),
            "another session id is a fresh Join"
        );
        s.insert((1, [7; 16])); // a duplicate takes no second place
        for k in 0..SPENT_JOINS as u64 - 1 {
            s.insert((1000 + k, [0; 16]));
        }
        assert!(s.contains(&(1, [7; 16])), "still within the bound");
        s.insert((99_999, [0; 16]));
        assert!(!s.contains(&(1, [7; 16])), "the oldest pair is evicted");
        assert_eq!(s.order.len(), SPENT_JOINS);
        assert_eq!(s.set.len(), SPENT_JOINS);
    }

    #[test]
    fn a_reused_session_id_never_overwrites_a_recording() {
        let out = std::env::temp_dir().join(format!("hapticnet-sdir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let a = session_dir(&out, 7);
        assert_eq!(a, out.join("session-7"));
        std::fs::create_dir_all(&a).unwrap();
        let b = session_dir(&out, 7);
        assert_eq!(b, out.join("session-7.2"));
        std::fs::create_dir_all(&b).unwrap();
        assert_eq!(session_dir(&out, 7), out.join("session-7.3"));
        assert_eq!(session_dir(&out, 8), out.join("session-8"));
        let _ = std::fs::remove_dir_all(&out);
    }
}
