//! A UDP proxy that impairs traffic with one [`Link`] per direction.
//!
//! Clients send to `listen`; each client address gets its own upstream socket
//! connected to `forward` (at most `max_clients` of them), so the server sees
//! one peer per client. Datagrams client -> server go through the `up` link,
//! server -> client through the `down` link; all clients share the two links,
//! as flows share a netem qdisc on an interface.
//!
//! Layout: tokio tasks only receive (one for `listen`, one per upstream
//! socket), stamp the arrival time and pass the datagram over a bounded
//! channel to a dedicated scheduling thread. That thread owns both links and
//! sends every packet when due: it sleeps on the channel with a timeout until
//! the model's `next_deadline()` minus `spin_ns`, then spins the rest. tokio's
//! timers are millisecond-granular; this thread is not (lateness is measured
//! and reported, typically tens of µs on an idle machine).
//!
//! Arrival times are those seen by the proxy, so the output is deterministic
//! for a seed only as far as the arrival order is (on loopback, it is).

use crate::link::{Delivered, Event, Link, Packet, TimeNs};
use crate::stats::LinkStats;
use crate::NetemConfig;
use hdrhistogram::Histogram;
use std::fmt;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::net::{SocketAddr, UdpSocket as StdUdpSocket};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TryRecvError, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;
use tokio::sync::{watch, Notify};
use tokio::task::JoinSet;

mod scheduler;
#[cfg(test)]
mod tests;

use scheduler::Scheduler;

/// Largest UDP payload, bytes.
const MAX_DATAGRAM_BYTES: usize = 65_535;
/// Datagrams the receive tasks may queue ahead of the scheduling thread.
const CHANNEL_CAPACITY: usize = 8192;
/// Receive buffers kept for reuse.
const POOL_CAPACITY: usize = 2048;
/// Pause after a receive error, so a persistent one cannot spin a core.
const ERROR_BACKOFF: Duration = Duration::from_millis(1);
/// Events buffered per link between two log flushes when `log` is set.
const LOG_BUFFER_EVENTS: usize = 65_536;

/// The two seeds the proxy gives its links: `up` gets `seed`, `down` gets
/// `seed + 0x9E3779B97F4A7C15` (wrapping), so the directions never share a stream.
pub fn direction_seeds(seed: u64) -> (u64, u64) {
    (seed, seed.wrapping_add(0x9E37_79B9_7F4A_7C15))
}

/// Called with a statistics snapshot at every interval and on
/// [`ProxyHandle::request_report`] (from the scheduling thread).
pub type Reporter = Arc<dyn Fn(&ProxyStats) + Send + Sync>;

/// What [`run_proxy`] needs.
#[derive(Clone)]
pub struct ProxyConfig {
    /// Where clients send (port 0 picks a free port; see [`ProxyHandle::local_addr`]).
    pub listen: SocketAddr,
    /// The server datagrams are forwarded to.
    pub forward: SocketAddr,
    /// Impairment client -> server.
    pub up: NetemConfig,
    /// Impairment server -> client.
    pub down: NetemConfig,
    /// Seed of both links (see [`direction_seeds`]).
    pub seed: u64,
    /// Most client addresses served at once; datagrams from further ones are
    /// dropped and counted in [`ProxyStats::clients_rejected`].
    pub max_clients: usize,
    /// Report statistics this often (`None`: only on request and at exit).
    pub stats_interval: Option<Duration>,
    /// Write every link event to this file (format in `docs/netem.md`).
    pub log: Option<PathBuf>,
    /// The scheduling thread spins instead of sleeping this close to a
    /// deadline, ns (0: never spin, lateness is then the OS timer slack).
    pub spin_ns: u64,
    /// Shutdown, report requests and the bound address.
    pub handle: ProxyHandle,
    /// Receives interval and requested reports.
    pub on_report: Option<Reporter>,
}

impl ProxyConfig {
    /// A proxy from `listen` to `forward` with perfect links, seed 1, 64
    /// clients, 50 µs of spinning, no interval reports and no log.
    pub fn new(listen: SocketAddr, forward: SocketAddr) -> ProxyConfig {
        ProxyConfig {
            listen,
            forward,
            up: NetemConfig::default(),
            down: NetemConfig::default(),
            seed: 1,
            max_clients: 64,
            stats_interval: None,
            log: None,
            spin_ns: 50_000,
            handle: ProxyHandle::new(),
            on_report: None,
        }
    }
}

impl fmt::Debug for ProxyConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ProxyConfig")
            .field("listen", &self.listen)
            .field("forward", &self.forward)
            .field("up", &self.up.to_string())
            .field("down", &self.down.to_string())
            .field("seed", &self.seed)
            .field("max_clients", &self.max_clients)
            .field("stats_interval", &self.stats_interval)
            .field("log", &self.log)
            .field("spin_ns", &self.spin_ns)
            .finish_non_exhaustive()
    }
}

/// Controls a running proxy from elsewhere: clone it before handing the
/// config to [`run_proxy`].
#[derive(Clone)]
pub struct ProxyHandle {
    inner: Arc<HandleInner>,
}

struct HandleInner {
    shutdown: AtomicBool,
    shutdown_notify: Notify,
    report_notify: Notify,
    bound: watch::Sender<Option<SocketAddr>>,
}

impl Default for ProxyHandle {
    fn default() -> Self {
        ProxyHandle::new()
    }
}

impl fmt::Debug for ProxyHandle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ProxyHandle")
            .field("shutdown", &self.inner.shutdown.load(Ordering::Relaxed))
            .field("bound", &*self.inner.bound.borrow())
            .finish()
    }
}

impl ProxyHandle {
    /// A fresh handle.
    pub fn new() -> ProxyHandle {
        ProxyHandle {
            inner: Arc::new(HandleInner {
                shutdown: AtomicBool::new(false),
                shutdown_notify: Notify::new(),
                report_notify: Notify::new(),
                bound: watch::channel(None).0,
            }),
        }
    }

    /// Asks the proxy to stop: [`run_proxy`] then returns the final statistics.
    /// Packets still queued in the links are discarded (counted).
    pub fn shutdown(&self) {
        self.inner.shutdown.store(true, Ordering::SeqCst);
        self.inner.shutdown_notify.notify_one();
    }

    /// True once [`ProxyHandle::shutdown`] was called.
    pub fn is_shutdown(&self) -> bool {
        self.inner.shutdown.load(Ordering::SeqCst)
    }

    /// Asks for one report through [`ProxyConfig::on_report`] (as SIGUSR1 does).
    pub fn request_report(&self) {
        self.inner.report_notify.notify_one();
    }

    /// The address the proxy listens on, once bound (waits until then).
    pub async fn local_addr(&self) -> SocketAddr {
        let mut rx = self.inner.bound.subscribe();
        loop {
            if let Some(a) = *rx.borrow_and_update() {
                return a;
            }
            if rx.changed().await.is_err() {
                // The sender lives in `inner`, which `self` keeps alive.
                std::future::pending::<()>().await;
            }
        }
    }

    async fn wait_shutdown(&self) {
        while !self.is_shutdown() {
            self.inner.shutdown_notify.notified().await;
        }
    }
}

/// Why the proxy could not run.
#[derive(Debug, thiserror::Error)]
pub enum ProxyError {
    /// The listening socket could not be set up.
    #[error("cannot bind {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The event log could not be created.
    #[error("cannot create log file {path}: {source}")]
    Log {
        /// The path asked for.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The scheduling thread could not start or died.
    #[error("scheduling thread: {0}")]
    Scheduler(String),
}

/// Statistics of a proxy run (or so far).
#[derive(Clone, Debug)]
pub struct ProxyStats {
    /// Client -> server link.
    pub up: LinkStats,
    /// Server -> client link.
    pub down: LinkStats,
    /// Client addresses learned.
    pub clients: usize,
    /// Datagrams from new clients refused because `max_clients` were served.
    pub clients_rejected: u64,
    /// Datagrams dropped because the scheduling thread fell behind (channel full).
    pub channel_full: u64,
    /// Datagrams the OS refused to send.
    pub send_errors: u64,
    /// Packets still queued in the up link (discarded at exit).
    pub up_queued: usize,
    /// Packets still queued in the down link.
    pub down_queued: usize,
    /// How late up packets left compared with their due time, ns.
    pub up_late_ns: Histogram<u64>,
    /// How late down packets left, ns.
    pub down_late_ns: Histogram<u64>,
    /// Log events lost because the buffer filled between flushes.
    pub events_lost: u64,
}

fn quantile_us(h: &Histogram<u64>, q: f64) -> f64 {
    if h.is_empty() {
        0.0
    } else {
        h.median_equivalent(h.value_at_quantile(q)) as f64 / 1000.0
    }
}

impl fmt::Display for ProxyStats {
    /// Three lines: `up key=value...`, `down key=value...`, `proxy key=value...`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "up {} queued={}", self.up, self.up_queued)?;
        writeln!(f, "down {} queued={}", self.down, self.down_queued)?;
        write!(
            f,
            "proxy clients={} clients_rejected={} channel_full={} send_errors={} events_lost={} \
             up_late_us_p50={:.1} up_late_us_p99={:.1} up_late_us_max={:.1} \
             down_late_us_p50={:.1} down_late_us_p99={:.1} down_late_us_max={:.1}",
            self.clients,
            self.clients_rejected,
            self.channel_full,
            self.send_errors,
            self.events_lost,
            quantile_us(&self.up_late_ns, 0.5),
            quantile_us(&self.up_late_ns, 0.99),
            quantile_us(&self.up_late_ns, 1.0),
            quantile_us(&self.down_late_ns, 0.5),
            quantile_us(&self.down_late_ns, 0.99),
            quantile_us(&self.down_late_ns, 1.0),
        )
    }
}

/// A datagram inside a link: which client it belongs to, and its bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Datagram {
    /// Index of the client (order in which addresses were learned).
    pub client: u32,
    /// The UDP payload.
    pub data: Vec<u8>,
}

impl Packet for Datagram {
    fn len_bytes(&self) -> usize {
        self.data.len()
    }
    fn flip_bit(&mut self, byte: usize, bit: u8) {
        self.data[byte] ^= 1 << bit;
    }
}

/// Reused receive buffers, so steady traffic does not allocate.
#[derive(Default)]
struct Pool(Mutex<Vec<Vec<u8>>>);

impl Pool {
    fn copy_of(&self, data: &[u8]) -> Vec<u8> {
        let mut v = self
            .0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop()
            .unwrap_or_default();
        v.clear();
        v.extend_from_slice(data);
        v
    }

    fn give_back(&self, v: Vec<u8>) {
        let mut p = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if p.len() < POOL_CAPACITY {
            p.push(v);
        }
    }
}

/// Counters written by the receive tasks.
#[derive(Default)]
struct Counters {
    clients_rejected: AtomicU64,
    channel_full: AtomicU64,
}

enum Msg {
    NewClient {
        idx: u32,
        addr: SocketAddr,
        socket: StdUdpSocket,
    },
    Up {
        at: Instant,
        dgram: Datagram,
    },
    Down {
        at: Instant,
        dgram: Datagram,
    },
    Report,
    Shutdown,
}

/// Runs the proxy until [`ProxyHandle::shutdown`]; returns the final statistics.
pub async fn run_proxy(cfg: ProxyConfig) -> Result<ProxyStats, ProxyError> {
    let epoch = Instant::now();
    let bind_err = |source| ProxyError::Bind {
        addr: cfg.listen,
        source,
    };
    let std_listen = StdUdpSocket::bind(cfg.listen).map_err(bind_err)?;
    std_listen.set_nonblocking(true).map_err(bind_err)?;
    let send_listen = std_listen.try_clone().map_err(bind_err)?;
    let listen = UdpSocket::from_std(std_listen).map_err(bind_err)?;
    let local = listen.local_addr().map_err(bind_err)?;
    let log = match &cfg.log {
        Some(path) => Some(BufWriter::new(File::create(path).map_err(|source| {
            ProxyError::Log {
                path: path.clone(),
                source,
            }
        })?)),
        None => None,
    };

    let (tx, rx) = mpsc::sync_channel(CHANNEL_CAPACITY);
    let pool = Arc::new(Pool::default());
    let counters = Arc::new(Counters::default());
    let (up_seed, down_seed) = direction_seeds(cfg.seed);
    let mut up = Link::new(cfg.up.clone(), up_seed);
    let mut down = Link::new(cfg.down.clone(), down_seed);
    let log_capacity = if log.is_some() { LOG_BUFFER_EVENTS } else { 0 };
    up.set_log_capacity(log_capacity);
    down.set_log_capacity(log_capacity);
    let sched = Scheduler {
        epoch,
        up,
        down,
        listen: send_listen,
        clients: Vec::new(),
        rx,
        pool: pool.clone(),
        log,
        counters: counters.clone(),
        send_errors: 0,
        up_late: late_histogram(),
        down_late: late_histogram(),
        on_report: cfg.on_report.clone(),
        spin_ns: cfg.spin_ns,
    };
    let (done_tx, done_rx) = tokio::sync::oneshot::channel();
    std::thread::Builder::new()
        .name("netem-sched".into())
        .spawn(move || {
            let _ = done_tx.send(sched.run());
        })
        .map_err(|e| ProxyError::Scheduler(e.to_string()))?;

    let recv = tokio::spawn(receive_clients(
        listen,
        cfg.forward,
        cfg.max_clients,
        tx.clone(),
        pool,
        counters,
    ));
    cfg.handle.inner.bound.send_replace(Some(local));

    // Capped (at ~136 years) so that adding it to an Instant cannot overflow.
    let max_interval = Duration::from_secs(1 << 32);
    let mut interval = cfg.stats_interval.filter(|d| !d.is_zero()).map(|d| {
        let d = d.min(max_interval);
        let mut i = tokio::time::interval_at(tokio::time::Instant::now() + d, d);
        i.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        i
    });
    loop {
        tokio::select! {
            _ = cfg.handle.wait_shutdown() => break,
            _ = cfg.handle.inner.report_notify.notified() => send_control(&tx, Msg::Report).await,
            _ = async { interval.as_mut().expect("guarded").tick().await }, if interval.is_some() => {
                send_control(&tx, Msg::Report).await
            }
        }
    }
    recv.abort();
    send_control(&tx, Msg::Shutdown).await;
    drop(tx);
    done_rx
        .await
        .map_err(|_| ProxyError::Scheduler("exited without statistics".into()))
}

/// Sends a control message, waiting (asynchronously) while the channel is full.
async fn send_control(tx: &SyncSender<Msg>, mut msg: Msg) {
    loop {
        match tx.try_send(msg) {
            Ok(()) | Err(TrySendError::Disconnected(_)) => return,
            Err(TrySendError::Full(m)) => {
                msg = m;
                tokio::time::sleep(Duration::from_millis(1)).await;
            }
        }
    }
}

fn late_histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, crate::stats::DELAY_HISTOGRAM_MAX_NS, 3)
        .expect("constant histogram bounds are valid")
}

/// Datagram for the scheduler, or count it lost if the scheduler lags.
/// Returns false once the scheduler is gone.
fn pass(tx: &SyncSender<Msg>, msg: Msg, counters: &Counters, pool: &Pool) -> bool {
    match tx.try_send(msg) {
        Ok(()) => true,
        Err(TrySendError::Full(m)) => {
            counters.channel_full.fetch_add(1, Ordering::Relaxed);
            if let Msg::Up { dgram, .. } | Msg::Down { dgram, .. } = m {
                pool.give_back(dgram.data);
            }
            true
        }
        Err(TrySendError::Disconnected(_)) => false,
    }
}

/// The `listen` socket's task: learns clients, opens their upstream sockets.
async fn receive_clients(
    listen: UdpSocket,
    forward: SocketAddr,
    max_clients: usize,
    tx: SyncSender<Msg>,
    pool: Arc<Pool>,
    counters: Arc<Counters>,
) {
    let mut known: std::collections::HashMap<SocketAddr, u32> = Default::default();
    // Dropping the set (when this task is aborted) aborts the upstream tasks.
    let mut upstream = JoinSet::new();
    let mut buf = vec![0u8; MAX_DATAGRAM_BYTES];
    loop {
        let (n, from) = match listen.recv_from(&mut buf).await {
            Ok(x) => x,
            Err(e) => {
                tracing::debug!("netem proxy: recv on listen socket: {e}");
                tokio::time::sleep(ERROR_BACKOFF).await;
                continue;
            }
        };
        let at = Instant::now();
        let idx = match known.get(&from) {
            Some(&i) => i,
            None => {
                if known.len() >= max_clients {
                    counters.clients_rejected.fetch_add(1, Ordering::Relaxed);
                    continue;
                }
                let idx = known.len() as u32;
                let sock = match open_upstream(forward) {
                    Ok(s) => s,
                    Err(e) => {
                        tracing::warn!("netem proxy: upstream socket for {from}: {e}");
                        counters.clients_rejected.fetch_add(1, Ordering::Relaxed);
                        continue;
                    }
                };
                let (send_half, recv_half) = sock;
                known.insert(from, idx);
                tracing::info!("netem proxy: client {idx} is {from}");
                // Never dropped: the scheduler must know the client before its data.
                send_control(
                    &tx,
                    Msg::NewClient {
                        idx,
                        addr: from,
                        socket: send_half,
                    },
                )
                .await;
                upstream.spawn(receive_server(
                    recv_half,
                    idx,
                    tx.clone(),
                    pool.clone(),
                    counters.clone(),
                ));
                idx
            }
        };
        let dgram = Datagram {
            client: idx,
            data: pool.copy_of(&buf[..n]),
        };
        if !pass(&tx, Msg::Up { at, dgram }, &counters, &pool) {
            return;
        }
    }
}

/// A socket connected to `forward`: a std handle for sending from the
/// scheduling thread and a tokio handle for receiving.
fn open_upstream(forward: SocketAddr) -> std::io::Result<(StdUdpSocket, UdpSocket)> {
    let any: SocketAddr = if forward.is_ipv4() {
        (std::net::Ipv4Addr::UNSPECIFIED, 0).into()
    } else {
        (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
    };
    let s = StdUdpSocket::bind(any)?;
    s.connect(forward)?;
    s.set_nonblocking(true)?;
    let send = s.try_clone()?;
    Ok((send, UdpSocket::from_std(s)?))
}

/// One upstream socket's task: server replies for client `idx`.
async fn receive_server(
    sock: UdpSocket,
    idx: u32,
    tx: SyncSender<Msg>,
    pool: Arc<Pool>,
    counters: Arc<Counters>,
) {
    let mut buf = vec![0u8; MAX_DATAGRAM_BYTES];
    loop {
        let n = match sock.recv(&mut buf).await {
            Ok(n) => n,
            // ICMP errors (server not there yet) surface here; keep going.
            Err(e) => {
                tracing::debug!("netem proxy: upstream {idx}: {e}");
                tokio::time::sleep(ERROR_BACKOFF).await;
                continue;
            }
        };
        let at = Instant::now();
        let dgram = Datagram {
            client: idx,
            data: pool.copy_of(&buf[..n]),
        };
        if !pass(&tx, Msg::Down { at, dgram }, &counters, &pool) {
            return;
        }
    }
}
