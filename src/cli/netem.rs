//! `hapticnet netem`: a UDP proxy with netem-style impairment per direction.

use anyhow::{Context, Result};
use clap::Args;
use netem::proxy::{run_proxy, ProxyConfig, ProxyStats};
use netem::NetemConfig;
use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// Arguments of `netem`.
#[derive(Debug, Args)]
pub struct NetemArgs {
    /// UDP address clients send to (port 0 picks a free port; printed as `listening ADDR`).
    #[arg(long)]
    pub listen: SocketAddr,
    /// UDP address of the server datagrams are forwarded to.
    #[arg(long)]
    pub forward: SocketAddr,
    /// Impairment client -> server, netem syntax, e.g. "delay 10ms 2ms loss 1%".
    #[arg(long, default_value = "")]
    pub up: String,
    /// Impairment server -> client, netem syntax.
    #[arg(long, default_value = "")]
    pub down: String,
    /// Seed of the impairment model (same seed and arrival order, same impairments).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print statistics every S seconds (also on SIGUSR1 and at exit).
    #[arg(long, value_name = "S")]
    pub stats_interval: Option<f64>,
    /// Write every impairment event to FILE.
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Most client addresses served at once.
    #[arg(long, default_value_t = 64)]
    pub max_clients: usize,
}

/// Prints a statistics report, each line prefixed with `prefix`.
fn print_stats(prefix: &str, s: &ProxyStats) {
    let mut out = std::io::stdout().lock();
    for line in s.to_string().lines() {
        let _ = writeln!(out, "{prefix} {line}");
    }
    let _ = out.flush();
}

/// Runs `netem` until SIGINT/SIGTERM.
pub fn run(a: &NetemArgs) -> Result<std::process::ExitCode> {
    let up = NetemConfig::parse(&a.up).with_context(|| format!("--up '{}'", a.up))?;
    let down = NetemConfig::parse(&a.down).with_context(|| format!("--down '{}'", a.down))?;
    let mut cfg = ProxyConfig::new(a.listen, a.forward);
    cfg.up = up;
    cfg.down = down;
    cfg.seed = a.seed;
    cfg.max_clients = a.max_clients;
    cfg.log = a.log.clone();
    if let Some(s) = a.stats_interval {
        let d = Duration::try_from_secs_f64(s)
            .ok()
            .filter(|d| !d.is_zero())
            .with_context(|| format!("--stats-interval must be a duration > 0 s (got {s})"))?;
        cfg.stats_interval = Some(d);
    }
    cfg.on_report = Some(Arc::new(|s: &ProxyStats| print_stats("stats", s)));
    tracing::info!(
        "netem seed {} up '{}' down '{}'",
        cfg.seed,
        cfg.up,
        cfg.down
    );
    let handle = cfg.handle.clone();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let stats = rt.block_on(async {
        let proxy = run_proxy(cfg);
        tokio::pin!(proxy);
        let addr = tokio::select! {
            addr = handle.local_addr() => addr,
            r = &mut proxy => {
                r.with_context(|| format!("netem proxy on {}", a.listen))?;
                anyhow::bail!("netem proxy stopped before binding");
            }
        };
        println!("listening {addr}");
        std::io::stdout().flush()?;
        let signals = {
            use tokio::signal::unix::{signal, SignalKind};
            let mut int = signal(SignalKind::interrupt()).context("SIGINT handler")?;
            let mut term = signal(SignalKind::terminate()).context("SIGTERM handler")?;
            let mut usr1 = signal(SignalKind::user_defined1()).context("SIGUSR1 handler")?;
            let h = handle.clone();
            tokio::spawn(async move {
                loop {
                    tokio::select! {
                        _ = int.recv() => break,
                        _ = term.recv() => break,
                        _ = usr1.recv() => h.request_report(),
                    }
                }
                h.shutdown();
            })
        };
        let stats = proxy.await.context("netem proxy")?;
        signals.abort();
        Ok::<_, anyhow::Error>(stats)
    })?;
    print_stats("final", &stats);
    Ok(std::process::ExitCode::SUCCESS)
}
