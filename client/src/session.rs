//! Joining a session and running the per-tick loop.

use crate::auth_link::{AuthLink, Refused};
use crate::pacer::{LatenessStats, Pacer, PacerConfig};
use protocol::{
    decode, encode_into, Header, Join, Leave, LeaveReason, Message, Packet, SessionConfig,
    SlotRequest, SoftwareVersion, TimingMode, Uplink, NO_TICK,
};
use recorder::Recorder;
use sim::netloop::jitter::JitterPolicy;
use sim::netloop::record::{
    UserRow, FLAG_CLAMPED, FLAG_C_HELD, FLAG_DEADLINE_MISSED, FLAG_PLAYOUT_LATE, FLAG_SAFETY_STOP,
    FLAG_WATCHDOG, FLAG_XJ_HELD,
};
use sim::netloop::watchdog::{ForceWatchdog, Transition, WatchdogConfig};
use sim::netloop::{LoopConfig, UserSide};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender};
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;

/// Client settings.
#[derive(Debug, Clone)]
pub struct ClientOptions {
    /// Server address.
    pub server: SocketAddr,
    /// Which slot to ask for.
    pub slot: SlotRequest,
    /// Session id (0 = the server's default session).
    pub session_id: u64,
    /// Directory for `user<N>.csv` (and `manifest.json` for user 1).
    pub out: PathBuf,
    /// Samples of a CSV force profile, if the session uses one.
    pub csv_profile: Option<Vec<f64>>,
    /// Give up joining after this long.
    pub join_timeout: Duration,
    /// In lockstep, give up waiting for the server's data of a tick after this long.
    pub data_timeout: Duration,
    /// Real-time loop settings (SCHED_FIFO priority, core).
    pub rt_priority: Option<i32>,
    /// Core to pin the loop thread to.
    pub pin_core: Option<usize>,
    /// Pace lockstep ticks at 1/T instead of as fast as possible.
    pub paced_lockstep: bool,
    /// Impair this client's two directions in-process (netem model).
    pub impairment: Option<crate::impair::Impairment>,
    /// Session secret: with it every datagram is authenticated; without it the client
    /// runs unauthenticated (and says so loudly).
    pub secret: Option<protocol::auth::Secret>,
    /// Force watchdog settings.
    pub watchdog: WatchdogOptions,
    /// Safety stop above this device speed on any axis, m/s.
    pub velocity_limit_m_s: f64,
    /// Safety stop when the passivity observer's energy falls below minus this, J
    /// (None: observe and record only).
    pub po_threshold_j: Option<f64>,
    /// Raw UDP or QUIC datagrams.
    pub transport: Transport,
}

/// How the datagrams travel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Transport {
    /// Raw UDP (the default).
    #[default]
    Udp,
    /// QUIC DATAGRAM frames over one TLS 1.3 connection; the server's certificate
    /// must have this SHA-256 (the pin).
    Quic {
        /// SHA-256 of the server's end-entity certificate (DER).
        server_cert_sha256: [u8; 32],
    },
}

/// The socket the session talks through: a connected UDP socket or a QUIC
/// connection. Both carry the same datagrams.
enum Link {
    Udp(UdpSocket),
    Quic(quinn::Connection),
}

/// A receive that failed: try again, or the link is gone for good.
enum RecvError {
    Transient,
    Closed(String),
}

impl Link {
    /// Sends one datagram, best effort.
    async fn send(&self, d: &[u8]) {
        match self {
            // ECONNREFUSED from a previous send shows up here on a connected socket.
            Link::Udp(s) => {
                let _ = s.send(d).await;
            }
            Link::Quic(c) => {
                let _ = c.send_datagram(bytes::Bytes::copy_from_slice(d));
            }
        }
    }

    /// Receives one datagram into `buf` (cancel safe).
    async fn recv(&self, buf: &mut [u8]) -> Result<usize, RecvError> {
        match self {
            Link::Udp(s) => s.recv(buf).await.map_err(|_| RecvError::Transient),
            Link::Quic(c) => match c.read_datagram().await {
                Ok(d) if d.len() <= buf.len() => {
                    buf[..d.len()].copy_from_slice(&d);
                    Ok(d.len())
                }
                Ok(_) => Err(RecvError::Transient),
                Err(e) => Err(RecvError::Closed(e.to_string())),
            },
        }
    }
}

/// Force watchdog settings (see `sim::netloop::watchdog`), converted to ticks at the
/// session's period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchdogOptions {
    /// Trip after this long without fresh VE data, ms.
    pub trip_ms: f64,
    /// Ramp the force to zero over this long, ms.
    pub ramp_ms: f64,
    /// Largest force change per tick, N.
    pub max_step_n: f64,
}

impl Default for WatchdogOptions {
    fn default() -> Self {
        use sim::netloop::watchdog::*;
        WatchdogOptions {
            trip_ms: DEFAULT_TRIP_MS,
            ramp_ms: DEFAULT_RAMP_MS,
            max_step_n: DEFAULT_MAX_STEP_N,
        }
    }
}

/// Why the client stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// Socket trouble.
    #[error("network: {0}")]
    Io(#[from] std::io::Error),
    /// Nobody answered the join.
    #[error("no answer from server {0} within {1:?} (is it running?)")]
    NoAnswer(SocketAddr, Duration),
    /// The server refused the join.
    #[error("server refused: {0:?}: {1}")]
    Refused(protocol::RejectReason, String),
    /// The server's config is unusable here.
    #[error("server config: {0}")]
    Config(String),
    /// The server went silent mid-run (lockstep).
    #[error("server silent for {0:?} at tick {1}")]
    ServerSilent(Duration, u64),
    /// Recording failed.
    #[error(transparent)]
    Record(#[from] recorder::RecordError),
    /// The QUIC link could not be set up (e.g. the server's certificate does not
    /// match the pin) or was lost.
    #[error(transparent)]
    Quic(#[from] crate::quic::QuicError),
}

/// What a finished client reports.
#[derive(Debug, Clone)]
pub struct ClientReport {
    /// Slot (1 or 2).
    pub user: usize,
    /// Ticks run.
    pub ticks: u64,
    /// How the run ended.
    pub end: String,
    /// Deadline misses (real time).
    pub missed: u64,
    /// Lateness p50 / p99 / max, µs.
    pub late_us: [f64; 3],
    /// Rows dropped by the recorder.
    pub dropped_rows: u64,
    /// True when the loop ran all its ticks or made a safety stop; false when the
    /// session ended early (peer or server gone, server shutdown).
    pub complete: bool,
    /// Force-watchdog state changes (trip, resume, recover); 0 when it never tripped.
    pub watchdog_transitions: u64,
}

enum NetEvent {
    Down(u64, protocol::Downlink),
    Leave(LeaveReason, String),
}

/// Joins `opts.server`, runs the session to its end, and records it.
pub async fn run_client(opts: ClientOptions) -> Result<ClientReport, ClientError> {
    let bind: SocketAddr = if opts.server.is_ipv4() {
        "0.0.0.0:0".parse().expect("literal")
    } else {
        "[::]:0".parse().expect("literal")
    };
    let (proxy, target) = match &opts.impairment {
        Some(imp) => {
            let (p, a) = crate::impair::Running::start(imp, opts.server).await;
            (Some(p), a)
        }
        None => (None, opts.server),
    };
    let out = match opts.transport {
        Transport::Udp => {
            let sock = UdpSocket::bind(bind).await?;
            sock.connect(target).await?;
            run_session(&opts, Link::Udp(sock)).await
        }
        Transport::Quic { server_cert_sha256 } => {
            match crate::quic::connect(target, server_cert_sha256, opts.join_timeout).await {
                Ok(q) => {
                    tracing::info!("QUIC link to {target} up (server certificate matches the pin)");
                    let out = run_session(&opts, Link::Quic(q.conn.clone())).await;
                    // The closing Leave is a datagram: give it time to leave before
                    // the connection closes.
                    q.close(Duration::from_millis(200)).await;
                    out
                }
                Err(e) => Err(e.into()),
            }
        }
    };
    if let Some(p) = proxy {
        if let Some(stats) = p.stop().await {
            let text = stats.to_string();
            tracing::info!("impairment: {text}");
            let path = opts.out.join(format!("netem-{}.txt", slot_name(opts.slot)));
            if let Err(e) = std::fs::write(&path, format!("{text}\n")) {
                tracing::warn!("write {}: {e}", path.display());
            }
        }
    }
    out
}

fn slot_name(s: SlotRequest) -> &'static str {
    match s {
        SlotRequest::One => "user1",
        SlotRequest::Two => "user2",
        SlotRequest::Any => "user",
    }
}

async fn run_session(opts: &ClientOptions, sock: Link) -> Result<ClientReport, ClientError> {
    let mut buf = vec![0u8; 4096];
    let mut tx = vec![0u8; protocol::MAX_PACKET_LEN + 2 * protocol::auth::TAG_LEN];
    let mut link = match &opts.secret {
        Some(s) => Some(AuthLink::new(s.clone(), crate::auth_link::random_nonce()?)),
        None => {
            tracing::warn!(
                "NO SESSION SECRET: this client runs UNAUTHENTICATED; anyone on the path \
                 can inject forces (set --secret, --secret-file or HAPTICNET_SECRET)"
            );
            None
        }
    };
    let mut unverified: Option<protocol::Reject> = None;
    let join = Packet::new(
        Header {
            sender: protocol::Sender::User1,
            session_id: opts.session_id,
            tick: 0,
            seq: 0,
            config_hash: 0,
        },
        Message::Join(Join {
            requested_slot: opts.slot,
            token: link.as_ref().map(AuthLink::token).unwrap_or_default(),
            client_version: SoftwareVersion::new(0, 1, 0),
        }),
    );
    let n = encode_into(&join, &mut tx).map_err(|e| ClientError::Config(e.to_string()))?;
    let n = match &link {
        Some(l) => l
            .seal_join(&mut tx, n)
            .ok_or_else(|| ClientError::Config("cannot seal the Join".into()))?,
        None => n,
    };
    let deadline = Instant::now() + opts.join_timeout;
    let mut welcome: Option<(protocol::Slot, SessionConfig, u64)> = None;
    let mut start: Option<TimingMode> = None;
    let mut start_at = Instant::now();
    let mut last_join = Instant::now() - Duration::from_secs(1);
    while start.is_none() || welcome.is_none() {
        let now = Instant::now();
        if now >= deadline {
            if let Some(r) = unverified {
                let text = format!("{} (unauthenticated answer: is the secret right?)", r.text);
                return Err(ClientError::Refused(r.reason, text));
            }
            return Err(ClientError::NoAnswer(opts.server, opts.join_timeout));
        }
        // Join again until both Welcome and Start are in: the server answers a repeated
        // Join with Welcome (and Start, once both users are in), so a lost Welcome or
        // Start costs one retry. Retries go at the lockstep retransmission cadence: once
        // both users are in, the server's peer timeout counts from the last Join it
        // heard, and at 200 ms a burst of only 5 lost Joins ended the session at tick 0.
        if (welcome.is_none() || start.is_none()) && now.duration_since(last_join) >= RETRANSMIT {
            sock.send(&tx[..n]).await;
            last_join = now;
        }
        let wait = RETRANSMIT.min(deadline - now);
        match tokio::time::timeout(wait, sock.recv(&mut buf)).await {
            Err(_) => continue,
            Ok(Err(RecvError::Transient)) => continue, // e.g. ECONNREFUSED: nobody listens yet
            Ok(Err(RecvError::Closed(e))) => {
                return Err(crate::quic::QuicError::Connect(e).into());
            }
            Ok(Ok(len)) => match receive(&mut link, &buf[..len]) {
                Ok(p) => match p.message {
                    Message::Welcome(w) => {
                        welcome = Some((w.slot, w.config, p.header.session_id));
                    }
                    // A Start may overtake its Welcome (reordering links): keep it.
                    Message::Start(s) => {
                        start = Some(s.timing);
                        start_at = instant_of_unix_us(s.start_unix_us);
                    }
                    Message::Reject(r) => return Err(ClientError::Refused(r.reason, r.text)),
                    _ => {}
                },
                Err(Refused::UnverifiedReject(r)) => {
                    tracing::warn!(
                        "unauthenticated Reject (ignored): {:?}: {}",
                        r.reason,
                        r.text
                    );
                    unverified = Some(r);
                }
                Err(Refused::Dropped(e)) => tracing::warn!("bad packet from server: {e}"),
            },
        }
    }
    let (slot, wire, sid) = welcome.expect("start implies welcome");
    let hash = protocol::config_hash(&wire);
    let cfg = protocol::convert::to_loop_config_for_user(
        &wire,
        slot.index(),
        opts.csv_profile.as_deref(),
    )
    .map_err(|e| ClientError::Config(e.to_string()))?;
    let user = slot.index() + 1;
    tracing::info!("joined session {sid} as user {user}: {:?}", wire);
    tracing::info!(
        "user {user}: tick 0 in {} µs",
        start_at
            .saturating_duration_since(Instant::now())
            .as_micros()
    );
    let w = opts.watchdog;
    let watchdog = WatchdogConfig::from_ms(cfg.period_s, w.trip_ms, w.ramp_ms, w.max_step_n);
    if user == 1 {
        write_manifest(opts, &cfg, &wire, &watchdog)?;
    }
    let rec = Recorder::<UserRow>::create(&opts.out.join(format!("user{user}.csv")))?;
    let sink = rec.sink();
    let (down_tx, down_rx): (SyncSender<NetEvent>, Receiver<NetEvent>) = sync_channel(4096);
    let (up_tx, mut up_rx) = tokio::sync::mpsc::channel::<(u64, Message)>(4096);
    let realtime = start == Some(TimingMode::Realtime);
    let lp = LoopParams {
        cfg,
        user_index: slot.index(),
        duration: wire.duration_ticks,
        realtime,
        paced: realtime || opts.paced_lockstep,
        data_timeout: opts.data_timeout,
        rt_priority: opts.rt_priority,
        pin_core: opts.pin_core,
        origin: start_at,
        watchdog,
        velocity_limit_m_s: opts.velocity_limit_m_s,
        po_threshold_j: opts.po_threshold_j,
    };
    let handle = std::thread::Builder::new()
        .name(format!("haptic-loop-{user}"))
        .spawn(move || run_loop(lp, down_rx, up_tx, sink))?;
    // Network side: datagrams both ways until the loop ends. A Heartbeat goes out
    // whenever nothing was sent for HEARTBEAT_INTERVAL (e.g. a lockstep client waiting
    // for its peer), so the server's silence timeout only fires for a peer that is gone.
    // The Join went out as seq 0; the session's packets are numbered from 2.
    let mut outbox = protocol::Outbox {
        sender: slot.sender(),
        session_id: sid,
        config_hash: hash,
        next_seq: 2,
    };
    let mut last_tick = 0u64;
    let mut last_sent = Instant::now();
    let mut beat = tokio::time::interval(HEARTBEAT_INTERVAL);
    loop {
        tokio::select! {
            m = up_rx.recv() => {
                let Some((tick, msg)) = m else { break };
                last_tick = tick;
                let p = outbox.packet(tick, msg);
                if let Some(len) = encode_sealed(&link, &p, &mut tx) {
                    sock.send(&tx[..len]).await;
                    last_sent = Instant::now();
                }
            }
            _ = beat.tick() => {
                if last_sent.elapsed() >= HEARTBEAT_INTERVAL {
                    let p = outbox.packet(last_tick, Message::Heartbeat);
                    if let Some(len) = encode_sealed(&link, &p, &mut tx) {
                        sock.send(&tx[..len]).await;
                        last_sent = Instant::now();
                    }
                }
            }
            r = sock.recv(&mut buf) => {
                let len = match r {
                    Ok(len) => len,
                    Err(RecvError::Transient) => continue,
                    // The QUIC connection is gone: the loop sees the network task end.
                    Err(RecvError::Closed(e)) => {
                        tracing::warn!("QUIC connection lost: {e}");
                        break;
                    }
                };
                let Ok(p) = receive(&mut link, &buf[..len]) else { continue };
                if p.header.session_id != sid || p.header.sender != protocol::Sender::Server {
                    continue;
                }
                let ev = match p.message {
                    Message::Downlink(d) => NetEvent::Down(p.header.tick, d),
                    Message::Leave(l) => NetEvent::Leave(l.reason, l.text),
                    _ => continue,
                };
                let _ = down_tx.try_send(ev);
            }
        }
    }
    // A lost link ends the loop too (it sees the channel close).
    drop(down_tx);
    let out = handle
        .join()
        .map_err(|_| ClientError::Config("loop thread panicked".into()))?;
    let summary = rec.close()?;
    let (ticks, end, complete, stats, watchdog_transitions) = out?;
    Ok(ClientReport {
        user,
        ticks,
        end,
        missed: stats.missed(),
        late_us: [stats.p50_us(), stats.p99_us(), stats.max_us()],
        dropped_rows: summary.dropped,
        complete,
        watchdog_transitions,
    })
}

/// Encodes `p` into `tx` and, with a secret, seals it; the datagram's length.
fn encode_sealed(link: &Option<AuthLink>, p: &Packet, tx: &mut [u8]) -> Option<usize> {
    let len = encode_into(p, tx).ok()?;
    match link {
        Some(l) => l.seal_up(tx, len),
        None => Some(len),
    }
}

/// Decodes a datagram from the server, verifying it first with a secret.
fn receive(link: &mut Option<AuthLink>, d: &[u8]) -> Result<Packet, Refused> {
    match link {
        Some(l) => l.open(d),
        None => decode(d).map_err(|e| Refused::Dropped(e.name())),
    }
}

fn write_manifest(
    opts: &ClientOptions,
    cfg: &LoopConfig,
    wire: &SessionConfig,
    watchdog: &WatchdogConfig,
) -> Result<(), ClientError> {
    std::fs::create_dir_all(&opts.out)?;
    let m = serde_json::json!({
        "config": cfg,
        "watchdog": watchdog,
        "mode": if wire.timing == TimingMode::Realtime { "realtime" } else { "lockstep" },
        "duration_ticks": wire.duration_ticks,
        "software_version": env!("CARGO_PKG_VERSION"),
        // Nothing in a run is random yet (impairment seeds come with netem).
        "seed": serde_json::Value::Null,
        "start_time_unix_s": std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0),
        "host": std::fs::read_to_string("/etc/hostname").unwrap_or_default().trim(),
        "server": opts.server.to_string(),
    });
    let path = opts.out.join("manifest.json");
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap_or_default())?;
    Ok(())
}

struct LoopParams {
    cfg: LoopConfig,
    user_index: usize,
    duration: u64,
    realtime: bool,
    paced: bool,
    data_timeout: Duration,
    rt_priority: Option<i32>,
    pin_core: Option<usize>,
    /// Wall-clock instant of tick 0 (both clients: Start arrival + START_DELAY).
    origin: Instant,
    /// Force watchdog settings, ticks.
    watchdog: WatchdogConfig,
    /// Safety stop above this device speed on any axis, m/s.
    velocity_limit_m_s: f64,
    /// Safety stop when the passivity observer falls below minus this, J.
    po_threshold_j: Option<f64>,
}

/// Received remote velocities kept for the playout buffer, ticks (the largest
/// playout delay a real-time client honours is one less).
const XJ_RING: usize = 64;

/// Downlinks of VE ticks later than the local tick wait in a ring of this many slots.
const FUTURE_SLOTS: usize = 64;

/// A lockstep client waiting this long for its tick's force sends its uplink again.
pub const RETRANSMIT: Duration = Duration::from_millis(10);

/// A client that sent nothing for this long sends a Heartbeat.
pub const HEARTBEAT_INTERVAL: Duration = Duration::from_millis(200);

/// Consecutive clamped ticks after which a run is stopped for safety.
pub const SAFETY_CLAMP_TICKS: u64 = 100;

/// Ticks run, how the run ended, whether it completed, the loop's lateness, and the
/// watchdog's transitions.
type LoopOut = Result<(u64, String, bool, LatenessStats, u64), ClientError>;

/// What the loop holds from the server: the newest VE force and remote velocity at or
/// before the local tick. Downlinks of later VE ticks (the server runs ahead when the
/// other user is ahead) wait in a fixed ring until the local tick reaches them, so a
/// client only ever applies data of a tick <= its own: every run is causal and
/// replayable. No allocation.
struct Inbox {
    xj: [f64; 3],
    xj_tick: Option<u64>,
    /// Every received remote velocity by tick modulo [`XJ_RING`] (playout buffer).
    ring: [Option<(u64, [f64; 3])>; XJ_RING],
    /// The sample the playout buffer used last (held when nothing fits).
    played: Option<(u64, [f64; 3])>,
    c: [f64; 3],
    c_tick: Option<u64>,
    future: [Option<(u64, protocol::Downlink)>; FUTURE_SLOTS],
}

impl Inbox {
    fn new() -> Inbox {
        Inbox {
            xj: [0.0; 3],
            xj_tick: None,
            ring: [None; XJ_RING],
            played: None,
            c: [0.0; 3],
            c_tick: None,
            future: [None; FUTURE_SLOTS],
        }
    }

    fn take(&mut self, tick: u64, d: &protocol::Downlink) {
        if self.c_tick.is_none_or(|old| tick > old) {
            self.c = d.c;
            self.c_tick = Some(tick);
        }
        if d.xj_tick != NO_TICK && self.xj_tick.is_none_or(|old| d.xj_tick > old) {
            self.xj = d.xj;
            self.xj_tick = Some(d.xj_tick);
        }
        if d.xj_tick != NO_TICK {
            self.ring[(d.xj_tick % XJ_RING as u64) as usize] = Some((d.xj_tick, d.xj));
        }
    }

    /// Playout buffer of `delay` ticks at tick `n`: the sample of tick n − delay if it
    /// has arrived, else the newest older one (or the last one played): the sample,
    /// its tick, and whether it was late for the buffer. Never goes back in time.
    fn playout(&mut self, n: u64, delay: u64) -> ([f64; 3], Option<u64>, bool) {
        let Some(want) = n.checked_sub(delay) else {
            return ([0.0; 3], None, false);
        };
        let exact = self.ring[(want % XJ_RING as u64) as usize].filter(|(t, _)| *t == want);
        let (pick, late) = match exact {
            Some(s) => (Some(s), false),
            None => (
                self.ring
                    .iter()
                    .flatten()
                    .filter(|(t, _)| *t < want)
                    .max_by_key(|(t, _)| *t)
                    .copied(),
                true,
            ),
        };
        let pick = match (pick, self.played) {
            (Some(p), Some(q)) if q.0 > p.0 => Some(q),
            (None, q) => q,
            (p, _) => p,
        };
        self.played = pick;
        match pick {
            Some((t, x)) => (x, Some(t), late),
            None => ([0.0; 3], None, late),
        }
    }

    /// Moves parked downlinks of ticks <= `n` in.
    fn release(&mut self, n: u64) {
        for i in 0..FUTURE_SLOTS {
            if let Some((tick, d)) = self.future[i] {
                if tick <= n {
                    self.take(tick, &d);
                    self.future[i] = None;
                }
            }
        }
    }

    /// Files an event at local tick `n`; returns the end text for a Leave.
    fn apply(&mut self, ev: NetEvent, n: u64) -> Option<String> {
        match ev {
            NetEvent::Down(tick, d) if tick > n => {
                self.future[(tick % FUTURE_SLOTS as u64) as usize] = Some((tick, d));
                None
            }
            NetEvent::Down(tick, d) => {
                self.take(tick, &d);
                None
            }
            NetEvent::Leave(r, text) => Some(format!("server ended the session: {r:?}: {text}")),
        }
    }
}

/// The monotonic instant of a wall-clock time in µs since the Unix epoch: now plus
/// the time left until it (now if it has passed or the clock is unset).
fn instant_of_unix_us(unix_us: u64) -> Instant {
    let now = Instant::now();
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64);
    now + Duration::from_micros(unix_us.saturating_sub(wall).min(10_000_000))
}

fn leave(reason: LeaveReason, text: impl Into<String>) -> Message {
    Message::Leave(Leave {
        reason,
        text: text.into(),
    })
}

fn run_loop(
    p: LoopParams,
    rx: Receiver<NetEvent>,
    tx: tokio::sync::mpsc::Sender<(u64, Message)>,
    sink: recorder::RowSink<UserRow>,
) -> LoopOut {
    let cfg = &p.cfg;
    let i = p.user_index;
    let t = cfg.period_s;
    let period = Duration::from_secs_f64(t);
    let mut me = UserSide::new(cfg, i).map_err(|e| ClientError::Config(e.to_string()))?;
    let mut stats = LatenessStats::for_period(period);
    let mut pacer = p.paced.then(|| {
        Pacer::new(PacerConfig {
            period,
            realtime_priority: p.rt_priority,
            pin_core: p.pin_core,
            origin: Some(p.origin),
            ..PacerConfig::with_period(period)
        })
    });
    let mut inbox = Inbox::new();
    let mut watchdog = ForceWatchdog::new(p.watchdog);
    let mut clamped_run = 0u64;
    // The delay this user runs at (the playout delay behind a buffer): a sample of
    // another age is flagged as held.
    let nominal = cfg.effective_delays()[i];
    let mut served: Option<u64> = None;
    let mut retransmits = 0u64;
    let playout = match cfg.jitter.map(|j| j.policy) {
        Some(JitterPolicy::Playout { delay_ticks }) if p.realtime => Some(delay_ticks as u64),
        _ => None,
    };
    let period_ns = u64::try_from(period.as_nanos()).unwrap_or(u64::MAX);
    let mut complete = false;
    let mut end = format!("done: {} ticks", p.duration);
    let mut n = 0u64;
    while n < p.duration {
        let mut late_us = 0.0;
        let mut flags = 0u32;
        let mut budget_end = None;
        if let Some(pc) = pacer.as_mut() {
            // Tick n belongs to wall-clock deadline origin + n·T. After a stall the
            // pacer skips to the next boundary; the ticks owed in between run back to
            // back (catch-up), so the tick number keeps matching the wall clock and
            // the other client, and the simulated device keeps real time. Each owed
            // tick records its own lateness and the deadline-missed flag.
            let deadline = p.origin + Duration::from_nanos(period_ns.saturating_mul(n));
            if served.is_none_or(|i| n > i) {
                let tt = pc.wait_next();
                stats.record_tick(&tt);
                served = Some(tt.deadline_index);
                if tt.missed || tt.skipped > 0 {
                    flags |= FLAG_DEADLINE_MISSED;
                }
            }
            let late = Instant::now().saturating_duration_since(deadline);
            late_us = late.as_secs_f64() * 1e6;
            if late > period / 2 {
                flags |= FLAG_DEADLINE_MISSED;
            }
            budget_end = Some(deadline + period.mul_f64(0.7));
        }
        // Take whatever arrived since the last tick.
        let mut stop = None;
        inbox.release(n);
        while let Ok(ev) = rx.try_recv() {
            if let Some(s) = inbox.apply(ev, n) {
                stop = Some(s);
            }
        }
        if let Some(s) = stop {
            end = s;
            break;
        }
        let x = me.velocity();
        // Real time with a playout policy: the client's buffer picks X_j[n − D]. In
        // lockstep the server's relay already models arrival and buffer.
        let (xj, used_xj_tick) = match playout {
            Some(dp) => {
                let (xj, t, late) = inbox.playout(n, dp);
                if late {
                    flags |= FLAG_PLAYOUT_LATE;
                }
                (xj, t)
            }
            None => (inbox.xj, inbox.xj_tick),
        };
        if used_xj_tick != n.checked_sub(nominal as u64) {
            flags |= FLAG_XJ_HELD;
        }
        let (o, y) = me.couple(cfg, x, xj);
        let up = Uplink { x, y, flags: 0 };
        let _ = tx.try_send((n, Message::Uplink(up)));
        // Wait for this tick's VE force. In lockstep a lost datagram would stall the
        // run: the uplink is sent again every RETRANSMIT until the force arrives
        // (the server answers a repeat with the same downlink), up to data_timeout.
        let give_up = Instant::now() + p.data_timeout;
        while inbox.c_tick != Some(n) {
            let wait = match budget_end {
                Some(b) if p.realtime => match b.checked_duration_since(Instant::now()) {
                    Some(w) => w,
                    None => break,
                },
                _ => match give_up.checked_duration_since(Instant::now()) {
                    Some(left) => left.min(RETRANSMIT),
                    None => Duration::ZERO,
                },
            };
            match rx.recv_timeout(wait) {
                Ok(ev) => {
                    if let Some(s) = inbox.apply(ev, n) {
                        stop = Some(s);
                        break;
                    }
                }
                Err(RecvTimeoutError::Timeout) if p.realtime => break,
                Err(RecvTimeoutError::Timeout) if Instant::now() < give_up => {
                    retransmits += 1;
                    let _ = tx.try_send((n, Message::Uplink(up)));
                }
                Err(RecvTimeoutError::Timeout) => {
                    let _ = tx.try_send((n, leave(LeaveReason::Timeout, "server silent")));
                    drop(tx);
                    return Err(ClientError::ServerSilent(p.data_timeout, n));
                }
                Err(RecvTimeoutError::Disconnected) => {
                    stop = Some("network task ended".into());
                    break;
                }
            }
        }
        if let Some(s) = stop {
            end = s;
            break;
        }
        if inbox.c_tick != Some(n) {
            flags |= FLAG_C_HELD;
        }
        let c = inbox.c;
        // The force limiter: after `trip_ticks` without a newer VE force the applied
        // force ramps to zero (bit-exact pass-through otherwise); the replay runs the
        // same.
        let lim = watchdog.apply_tick(inbox.c_tick, c);
        if lim.degraded {
            flags |= FLAG_WATCHDOG;
        }
        if let Some(tr) = lim.transition {
            log_transition(i + 1, n, tr);
        }
        let act = me.actuate(cfg, n, lim.force);
        flags |= act.flags;
        clamped_run = if act.flags & FLAG_CLAMPED != 0 {
            clamped_run + 1
        } else {
            0
        };
        let safety = clamped_run >= SAFETY_CLAMP_TICKS;
        if safety {
            flags |= FLAG_SAFETY_STOP;
        }
        sink.push(UserRow {
            tick: n,
            t_s: n as f64 * t,
            r: act.r,
            x,
            o,
            y,
            c,
            xj_tick: used_xj_tick,
            c_tick: inbox.c_tick,
            late_us,
            flags,
            po_energy_j: act.po_energy_j,
        });
        n += 1;
        // Further safety layers: a velocity limit and the passivity observer.
        let fast = x.iter().any(|v| v.abs() > p.velocity_limit_m_s);
        let active = p.po_threshold_j.is_some_and(|th| act.po_energy_j < -th);
        if (fast || active) && !safety {
            end = if fast {
                format!(
                    "safety stop at tick {}: device velocity above the {} m/s limit",
                    n - 1,
                    p.velocity_limit_m_s
                )
            } else {
                format!(
                    "safety stop at tick {}: passivity observer at {:.4} J, below -{} J (the loop is generating energy)",
                    n - 1,
                    act.po_energy_j,
                    p.po_threshold_j.unwrap_or(0.0)
                )
            };
            let _ = tx.try_send((n, leave(LeaveReason::SafetyStop, end.clone())));
            complete = true;
            break;
        }
        if safety {
            end = format!("safety stop at tick {}: force clamped at the device limit for {SAFETY_CLAMP_TICKS} ticks", n - 1);
            let _ = tx.try_send((n, leave(LeaveReason::SafetyStop, end.clone())));
            complete = true;
            break;
        }
    }
    if n >= p.duration {
        let _ = tx.try_send((n, leave(LeaveReason::Done, end.clone())));
        complete = true;
    }
    drop(tx);
    if retransmits > 0 {
        end.push_str(&format!(
            " ({retransmits} lockstep uplinks sent again after a loss)"
        ));
    }
    Ok((n, end, complete, stats, watchdog.transitions()))
}

/// Logs a watchdog state change (rare: not on the per-tick path).
#[cold]
fn log_transition(user: usize, n: u64, tr: Transition) {
    match tr {
        Transition::Tripped => tracing::warn!(
            "user {user}: no VE data: watchdog tripped at tick {n}, force ramping to zero (session degraded)"
        ),
        Transition::Resuming => {
            tracing::warn!("user {user}: VE data back at tick {n}, force slewing back")
        }
        Transition::Recovered => {
            tracing::info!("user {user}: watchdog recovered at tick {n}, session no longer degraded")
        }
    }
}
