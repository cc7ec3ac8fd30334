//! `hapticnet server` and `hapticnet client`.

pub use super::session_args::{SessionArgs, SessionParams};
use anyhow::{Context, Result};
use clap::Args;
use protocol::SlotRequest;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// How the datagrams travel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum TransportArg {
    /// Raw UDP datagrams.
    #[default]
    Udp,
    /// QUIC DATAGRAM frames over TLS 1.3 (the server's certificate pinned by the clients).
    Quic,
}

impl TransportArg {
    /// The flag value.
    pub fn name(self) -> &'static str {
        match self {
            TransportArg::Udp => "udp",
            TransportArg::Quic => "quic",
        }
    }
}

/// Arguments of `server`.
#[derive(Debug, Args)]
pub struct ServerArgs {
    /// UDP address to listen on (port 0 picks a free port; QUIC runs over UDP too).
    #[arg(long, default_value = "127.0.0.1:7700")]
    pub listen: SocketAddr,
    /// Recording directory (`<out>/session-<id>/server.csv`).
    #[arg(long, default_value = "runs/server")]
    pub out: PathBuf,
    /// A started session whose peer is silent this long ends, ms.
    #[arg(long, default_value_t = 1000)]
    pub peer_timeout_ms: u64,
    /// A session that has not started (both users joined) this long after its first
    /// Join ends and frees its slots, ms (1..=3 600 000).
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..=3_600_000))]
    pub join_timeout_ms: u64,
    /// Most sessions the server hosts at once; a Join beyond it is refused
    /// SessionFull (1..=4096).
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u64).range(1..=4096))]
    pub max_sessions: u64,
    #[command(flatten)]
    pub session: SessionArgs,
    #[command(flatten)]
    pub secret: super::secret::SecretArgs,
    /// Watchdog: a real-time session whose user is silent this long is degraded, ms.
    #[arg(long, default_value_t = sim::netloop::watchdog::DEFAULT_TRIP_MS)]
    pub watchdog_ms: f64,
    /// Host a session config that `predict` calls unstable or marginal (an
    /// experiment); its recordings are marked.
    #[arg(long)]
    pub allow_unstable: bool,
    /// udp, or quic (TLS 1.3; prints `cert-sha256 <hex>` for the clients to pin).
    #[arg(long, value_enum, default_value_t = TransportArg::Udp)]
    pub transport: TransportArg,
    /// QUIC: PEM certificate chain to present (default: a fresh self-signed one).
    #[arg(long, requires = "key")]
    pub cert: Option<PathBuf>,
    /// QUIC: PEM private key of --cert.
    #[arg(long, requires = "cert")]
    pub key: Option<PathBuf>,
    /// Serve a live view of the server's newest active session on this loopback
    /// address (default 127.0.0.1:7781): V, C1, the Y used, effective uplink delays,
    /// server events, the prediction (`docs/live.md`).
    #[arg(long, num_args = 0..=1, default_missing_value = SERVER_LIVE_ADDR)]
    pub live: Option<SocketAddr>,
}

/// Default address of `server --live` without a value (beside `run --live`'s 7780).
pub const SERVER_LIVE_ADDR: &str = "127.0.0.1:7781";

/// The stability guard ([`sim::check::stability_guard`]): the prediction for every
/// active axis of the session config at its effective delay; an error unless every
/// axis is stable or `allow` is set. Returns the note recorded
/// in each session's `session.json`.
pub fn stability_guard(s: &SessionParams, allow: bool) -> Result<String> {
    // The decision lives in sim (every active axis); this shell only logs it.
    let note = sim::check::stability_guard(&s.loop_config()?, allow)?;
    if note.unstable {
        tracing::warn!(
            "hosting an UNSTABLE session config (--allow-unstable): {}",
            note.text
        );
    }
    Ok(note.text)
}

/// Runs `server` until SIGINT/SIGTERM.
pub fn server(a: &ServerArgs) -> Result<std::process::ExitCode> {
    let session = a.session.resolve()?;
    let wire = session.wire()?;
    let stability = stability_guard(&session, a.allow_unstable)?;
    // The operator sees what this server hosts and what is predicted for it (on
    // stderr: `run` reads only the address lines from stdout).
    if let super::loop_args::CouplingSource::Designed(note) = &session.lp.coupling_source {
        eprintln!("server config: {note}");
    }
    eprintln!("server config: hosting {}", session.describe());
    eprintln!("server prediction: {stability}");
    let secret = a.secret.resolve()?;
    let live = match a.live {
        Some(addr) => {
            let cfg = session.loop_config()?;
            let axis = sim::plant::Axis::ALL
                .into_iter()
                .find(|ax| cfg.axes[ax.index()])
                .unwrap_or(sim::plant::Axis::X);
            let hosted = super::live::server_view::Hosted {
                period_s: cfg.period_s,
                predicted_rho: Some(sim::predict::predict(&cfg, axis)?.max_root_modulus),
                stability: stability.clone(),
            };
            Some(super::live::server_view::start(addr, &a.out, hosted)?)
        }
        None => None,
    };
    let live_line = live.as_ref().map(|l| format!("live: http://{}/", l.addr()));
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    anyhow::ensure!(
        a.transport == TransportArg::Quic || a.cert.is_none(),
        "--cert/--key need --transport quic"
    );
    rt.block_on(async {
        let opts = server::ServerOptions {
            config: wire,
            out: a.out.clone(),
            peer_timeout_ms: a.peer_timeout_ms,
            max_sessions: a.max_sessions as usize,
            join_timeout_ms: a.join_timeout_ms,
            secret,
            watchdog_ms: a.watchdog_ms,
            stability,
            allow_unstable: a.allow_unstable,
            force_path_ticks: {
                let c = session.loop_config()?;
                [c.uplink, c.downlink]
            },
        };
        use std::io::Write;
        let stats = match a.transport {
            TransportArg::Udp => {
                let sock = tokio::net::UdpSocket::bind(a.listen)
                    .await
                    .with_context(|| format!("cannot bind {} (port taken?)", a.listen))?;
                grow_receive_buffer(&sock, RECEIVE_BUFFER_BYTES);
                println!("listening {}", sock.local_addr()?);
                if let Some(l) = &live_line {
                    println!("{l}");
                }
                std::io::stdout().flush()?;
                server::serve(sock, opts, shutdown_signal()).await?
            }
            TransportArg::Quic => {
                let cert = match (&a.cert, &a.key) {
                    (Some(c), Some(k)) => server::ServerCert::load(c, k)?,
                    _ => server::ServerCert::self_signed()?,
                };
                let ep = server::quic::endpoint(a.listen, &cert)
                    .with_context(|| format!("cannot listen on {} (port taken?)", a.listen))?;
                println!("listening {}", ep.local_addr()?);
                println!("cert-sha256 {}", cert.sha256_hex());
                if let Some(l) = &live_line {
                    println!("{l}");
                }
                std::io::stdout().flush()?;
                server::serve_quic(ep, opts, shutdown_signal()).await?
            }
        };
        eprintln!(
            "server: {} datagrams, rejected {:?}, {} after their session ended ({} of them \
             retransmitted Joins), {} rebinds, sessions {:?}",
            stats.received,
            stats.rejected,
            stats.after_end,
            stats.join_retransmissions,
            stats.rebinds,
            stats.sessions_ended
        );
        Ok::<_, anyhow::Error>(())
    })?;
    if let Some(l) = live {
        // The last frame says the server stopped; then the page's stream ends.
        l.finish(None);
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// Longest `client --join-timeout`, s (one hour; a larger value would overflow the
/// timer's `Duration`, which used to panic at 1e30).
const MAX_JOIN_TIMEOUT_S: f64 = 3600.0;

/// Receive buffer asked for on the server's socket: a flood of hostile datagrams must
/// not crowd the legitimate 1 kHz packets out of the kernel's queue while the server
/// is descheduled (the kernel caps it at `net.core.rmem_max`).
const RECEIVE_BUFFER_BYTES: usize = 4 << 20;

/// SO_RCVBUF through `socket2` (already in the dependency tree via tokio) instead of
/// a hand-written `setsockopt`: no `unsafe`, and the same call on every platform.
fn grow_receive_buffer(sock: &tokio::net::UdpSocket, bytes: usize) {
    if let Err(e) = socket2::SockRef::from(sock).set_recv_buffer_size(bytes) {
        tracing::warn!("SO_RCVBUF: {e}");
    }
}

async fn shutdown_signal() {
    use tokio::signal::unix::{signal, SignalKind};
    let mut term = signal(SignalKind::terminate()).expect("SIGTERM handler");
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {},
        _ = term.recv() => {},
    }
}

/// Arguments of `client`.
#[derive(Debug, Args)]
pub struct ClientArgs {
    /// Server address.
    #[arg(long)]
    pub server: SocketAddr,
    /// User slot 1 or 2 (default: any free slot).
    #[arg(long)]
    pub user: Option<u8>,
    /// Session id (0 = the server's default).
    #[arg(long, default_value_t = 0)]
    pub session: u64,
    /// Recording directory.
    #[arg(long, default_value = "runs/client")]
    pub out: PathBuf,
    /// Force profile samples (one number per line or CSV first column, N per tick).
    #[arg(long)]
    pub profile_csv: Option<PathBuf>,
    /// The device this client announces in its Join: `phantom` (the simulated
    /// PHANToM Premium 1.5 at 1 kHz) or `phantom@HZ` (the same model servoed at HZ);
    /// the server refuses a coupling stiffer than its stable maximum.
    #[arg(long, default_value = "phantom")]
    pub device: String,
    /// Give up joining after this many seconds (at most 3600).
    #[arg(long, default_value_t = 5.0)]
    pub join_timeout: f64,
    /// SCHED_FIFO priority for the loop thread (falls back with a warning).
    #[arg(long)]
    pub rt_priority: Option<i32>,
    /// Pin the loop thread to this core.
    #[arg(long)]
    pub pin_core: Option<usize>,
    /// Pace lockstep ticks at 1/T.
    #[arg(long)]
    pub paced: bool,
    /// Impair this client's uplink (client → server), netem syntax, e.g.
    /// "delay 2ms 500us 25% distribution normal loss 1%".
    #[arg(long)]
    pub netem_up: Option<String>,
    /// Impair this client's downlink (server → client), netem syntax.
    #[arg(long)]
    pub netem_down: Option<String>,
    /// Seed of the impairment.
    #[arg(long, default_value_t = 1)]
    pub netem_seed: u64,
    /// Safety stop when the device moves faster than this on any axis, m/s.
    #[arg(long, default_value_t = 2.0)]
    pub velocity_limit: f64,
    /// The device wrapper's impulse limit and ramp on enable.
    #[command(flatten)]
    pub device_limits: super::device_limit_args::DeviceLimitArgs,
    /// Safety stop when the passivity observer's energy falls below minus this, J
    /// (`inf`: observe and record only). Measured here: stable runs stay above
    /// -0.07 J; the unstable thesis pick at d = 2 passes -1 J at tick 115.
    #[arg(long, default_value_t = 1.0)]
    pub po_threshold: f64,
    #[command(flatten)]
    pub secret: super::secret::SecretArgs,
    /// Force watchdog: trip after this long without a fresh VE force (one newer than
    /// the last applied), ms.
    #[arg(long, default_value_t = sim::netloop::watchdog::DEFAULT_TRIP_MS)]
    pub watchdog_ms: f64,
    /// Force watchdog: ramp the force to zero over this long, ms.
    #[arg(long, default_value_t = sim::netloop::watchdog::DEFAULT_RAMP_MS)]
    pub watchdog_ramp_ms: f64,
    /// Force watchdog: largest force change per tick, N.
    #[arg(long, default_value_t = sim::netloop::watchdog::DEFAULT_MAX_STEP_N)]
    pub watchdog_max_step: f64,
    /// udp, or quic (needs --server-cert-sha256 or --server-cert).
    #[arg(long, value_enum, default_value_t = TransportArg::Udp)]
    pub transport: TransportArg,
    /// Real time: end the run early (exit 3) when the server sent nothing for this
    /// long, ms (the force watchdog has faded the force long before).
    #[arg(long, default_value_t = 1000)]
    pub peer_timeout_ms: u64,
    /// QUIC: the server certificate's SHA-256 (hex, as the server prints it).
    #[arg(long, conflicts_with = "server_cert")]
    pub server_cert_sha256: Option<String>,
    /// QUIC: pin the first certificate of this PEM file.
    #[arg(long)]
    pub server_cert: Option<PathBuf>,
}

/// The transport the client flags ask for.
fn transport(a: &ClientArgs) -> Result<client::Transport> {
    let pin = match (&a.server_cert_sha256, &a.server_cert) {
        (Some(h), _) => Some(client::quic::parse_sha256(h)?),
        (None, Some(p)) => Some(client::quic::sha256_of_pem(p)?),
        (None, None) => None,
    };
    match (a.transport, pin) {
        (TransportArg::Udp, None) => Ok(client::Transport::Udp),
        (TransportArg::Udp, Some(_)) => {
            anyhow::bail!("--server-cert-sha256/--server-cert need --transport quic")
        }
        (TransportArg::Quic, Some(server_cert_sha256)) => {
            Ok(client::Transport::Quic { server_cert_sha256 })
        }
        (TransportArg::Quic, None) => anyhow::bail!(
            "--transport quic needs the server's certificate pinned: --server-cert-sha256 HEX \
             (the server prints `cert-sha256 <hex>`) or --server-cert FILE"
        ),
    }
}

/// The capabilities of a `--device` name: `phantom` or `phantom@HZ`.
pub fn parse_device(name: &str) -> Result<protocol::DeviceCaps> {
    if name == "phantom" {
        return Ok(protocol::DeviceCaps::phantom());
    }
    let hz = name
        .strip_prefix("phantom@")
        .with_context(|| format!("--device {name}: expected phantom or phantom@HZ"))?;
    let hz: f64 = hz
        .parse()
        .ok()
        .filter(|h: &f64| h.is_finite() && (1.0..=100_000.0).contains(h))
        .with_context(|| format!("--device {name}: HZ must be a number in 1..=100000"))?;
    Ok(protocol::DeviceCaps::of(
        &sim::device::simulated::phantom_info(hz),
    ))
}

/// Reads a force-profile CSV: first column, one sample per tick, N.
pub fn read_profile_csv(p: &PathBuf) -> Result<Vec<f64>> {
    let text = std::fs::read_to_string(p).with_context(|| format!("read {}", p.display()))?;
    let mut v = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let f = line.split(',').next().unwrap_or("").trim();
        if f.is_empty() || (i == 0 && f.parse::<f64>().is_err()) {
            continue;
        }
        let x: f64 = f
            .parse()
            .with_context(|| format!("{} line {}: bad number '{f}'", p.display(), i + 1))?;
        anyhow::ensure!(x.is_finite(), "{} line {}: not finite", p.display(), i + 1);
        v.push(x);
    }
    Ok(v)
}

/// The in-process impairment the netem flags ask for (None without any).
fn impairment(a: &ClientArgs) -> Result<Option<client::impair::Impairment>> {
    if a.netem_up.is_none() && a.netem_down.is_none() {
        return Ok(None);
    }
    let parse = |s: &Option<String>, which: &str| -> Result<netem::NetemConfig> {
        match s {
            None => Ok(netem::NetemConfig::default()),
            Some(t) => t
                .parse()
                .map_err(|e| anyhow::anyhow!("--netem-{which} '{t}': {e}")),
        }
    };
    let slot = a.user.map_or("user".to_string(), |u| format!("user{u}"));
    Ok(Some(client::impair::Impairment {
        up: parse(&a.netem_up, "up")?,
        down: parse(&a.netem_down, "down")?,
        seed: a.netem_seed,
        log: Some(a.out.join(format!("netem-{slot}.log"))),
    }))
}

/// Runs `client`.
pub fn client(a: &ClientArgs) -> Result<std::process::ExitCode> {
    let slot = match a.user {
        None => SlotRequest::Any,
        Some(1) => SlotRequest::One,
        Some(2) => SlotRequest::Two,
        Some(o) => anyhow::bail!("--user must be 1 or 2 (got {o})"),
    };
    anyhow::ensure!(
        a.join_timeout.is_finite() && a.join_timeout > 0.0 && a.join_timeout <= MAX_JOIN_TIMEOUT_S,
        "--join-timeout must be > 0 and at most {MAX_JOIN_TIMEOUT_S} s (got {})",
        a.join_timeout
    );
    anyhow::ensure!(
        a.velocity_limit.is_finite() && a.velocity_limit > 0.0,
        "--velocity-limit must be > 0 m/s"
    );
    anyhow::ensure!(
        !a.po_threshold.is_nan() && a.po_threshold >= 0.0,
        "--po-threshold must be >= 0 J (inf: record only)"
    );
    let limits = a.device_limits.resolve()?;
    let opts = client::ClientOptions {
        server: a.server,
        slot,
        session_id: a.session,
        out: a.out.clone(),
        csv_profile: a.profile_csv.as_ref().map(read_profile_csv).transpose()?,
        device: parse_device(&a.device)?,
        join_timeout: Duration::from_secs_f64(a.join_timeout),
        data_timeout: Duration::from_secs(2),
        rt_priority: a.rt_priority,
        pin_core: a.pin_core,
        paced_lockstep: a.paced,
        impairment: impairment(a)?,
        velocity_limit_m_s: a.velocity_limit,
        impulse_limit_n: limits.impulse_limit_n,
        enable_ramp_ms: limits.enable_ramp_ms,
        po_threshold_j: a.po_threshold.is_finite().then_some(a.po_threshold),
        secret: a.secret.resolve()?,
        watchdog: client::session::WatchdogOptions {
            trip_ms: a.watchdog_ms,
            ramp_ms: a.watchdog_ramp_ms,
            max_step_n: a.watchdog_max_step,
        },
        transport: transport(a)?,
        server_timeout: Duration::from_millis(a.peer_timeout_ms.max(1)),
    };
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let r = match rt.block_on(client::run_client(opts)) {
        Ok(r) => r,
        Err(e) => {
            // Its own exit code per outcome (client/src/exit.rs).
            eprintln!("error: {e}");
            return Ok(std::process::ExitCode::from(client::exit::of_error(&e)));
        }
    };
    println!(
        "user {}: {} ticks, {}; deadline misses {}, lateness p50 {:.0} µs p99 {:.0} µs max {:.0} µs",
        r.user, r.ticks, r.end, r.missed, r.late_us[0], r.late_us[1], r.late_us[2]
    );
    if r.watchdog_transitions > 0 {
        eprintln!(
            "user {}: force watchdog changed state {} times (session was degraded)",
            r.user, r.watchdog_transitions
        );
    }
    if !r.complete {
        eprintln!("user {}: the session ended early: {}", r.user, r.end);
    }
    Ok(std::process::ExitCode::from(client::exit::of_report(&r)))
}
