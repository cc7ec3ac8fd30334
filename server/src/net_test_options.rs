//! The sans-IO server tests' common fixture: the options of a server hosting the
//! thesis-x loop in lockstep (T = 1 ms, Ke = 1 N/m, be = 17 N·s/m, k = 10 N/m), and
//! a loopback address. Each test file sets the timeouts and limits it is about.

use super::ServerOptions;
use protocol::auth::Secret;
use protocol::{Axes, HumanForceProfile, SessionConfig, TimingMode};
use std::net::SocketAddr;

/// The fixture's join timeout, ms.
pub(super) const JOIN_TIMEOUT_MS: u64 = 300;

/// A server recording under `out`, lockstep for `duration_ticks`, authenticated with
/// `secret` when given; peer timeout 1 s, join timeout 300 ms, 8 sessions at most.
pub(super) fn options(
    out: &std::path::Path,
    secret: Option<&[u8]>,
    duration_ticks: u64,
) -> ServerOptions {
    ServerOptions {
        config: SessionConfig {
            scheme: Default::default(),
            plant: "thesis-x".into(),
            period_s: 0.001,
            delay_ticks: 1,
            ke: 1.0,
            be: 17.0,
            k: 10.0,
            b: 0.0,
            ks: 1.0,
            axes: Axes::X,
            timing: TimingMode::Lockstep,
            duration_ticks,
            profiles: [HumanForceProfile::step(1.0, 0); 2],
            jitter: protocol::JitterSpec::NONE,
        },
        out: out.to_path_buf(),
        peer_timeout_ms: 1_000,
        max_sessions: 8,
        join_timeout_ms: JOIN_TIMEOUT_MS,
        secret: secret.map(|s| Secret::new(s.to_vec()).unwrap()),
        watchdog_ms: 50.0,
        stability: String::new(),
        allow_unstable: false,
        force_path_ticks: [[0, 0], [0, 0]],
    }
}

/// 127.0.0.1:`port`.
pub(super) fn addr(port: u16) -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], port))
}
