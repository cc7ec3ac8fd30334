//! Link impairment inside the client process: the same sans-IO netem model and
//! proxy as `hapticnet netem`, run as a task of the client's own runtime between
//! its socket and the server, so one flag impairs this client's two directions.

use netem::proxy::{run_proxy, ProxyConfig, ProxyHandle, ProxyStats};
use netem::NetemConfig;
use std::net::SocketAddr;
use std::path::PathBuf;

/// What to impair.
#[derive(Debug, Clone)]
pub struct Impairment {
    /// Client → server, netem syntax.
    pub up: NetemConfig,
    /// Server → client, netem syntax.
    pub down: NetemConfig,
    /// Seed of both links.
    pub seed: u64,
    /// Event log file (every impaired packet).
    pub log: Option<PathBuf>,
}

/// A running in-process proxy.
pub struct Running {
    handle: ProxyHandle,
    task: tokio::task::JoinHandle<Result<ProxyStats, netem::proxy::ProxyError>>,
}

impl Running {
    /// Starts the proxy on an ephemeral loopback port forwarding to `server`;
    /// returns it and the address the client must send to.
    pub async fn start(imp: &Impairment, server: SocketAddr) -> (Running, SocketAddr) {
        let listen: SocketAddr = if server.is_ipv4() {
            "127.0.0.1:0".parse().expect("literal")
        } else {
            "[::1]:0".parse().expect("literal")
        };
        let mut cfg = ProxyConfig::new(listen, server);
        cfg.up = imp.up.clone();
        cfg.down = imp.down.clone();
        cfg.seed = imp.seed;
        cfg.max_clients = 1;
        cfg.log = imp.log.clone();
        let handle = cfg.handle.clone();
        let task = tokio::spawn(run_proxy(cfg));
        let addr = handle.local_addr().await;
        (Running { handle, task }, addr)
    }

    /// Stops the proxy and returns its statistics (None if it failed).
    pub async fn stop(self) -> Option<ProxyStats> {
        self.handle.shutdown();
        match self.task.await {
            Ok(Ok(s)) => Some(s),
            Ok(Err(e)) => {
                tracing::error!("impairment proxy: {e}");
                None
            }
            Err(e) => {
                tracing::error!("impairment proxy task: {e}");
                None
            }
        }
    }
}
