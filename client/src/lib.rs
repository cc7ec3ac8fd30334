//! # client — one user's device, virtual coupling and 1 kHz loop
//!
//! [`session`] joins a server and runs the loop: a tokio task moves datagrams, a
//! dedicated thread ([`pacer`]) runs steps 1-3 and 6 of `sim::netloop` per tick and
//! talks to the network task through bounded channels. [`auth_link`] authenticates
//! the datagrams when a session secret is set; [`quic`] carries them over QUIC
//! (TLS 1.3, pinned server certificate) instead of raw UDP. [`core`] holds the
//! loop's stall, freshness and liveness decisions, sans-IO; [`exit`] the exit codes
//! of `hapticnet client`.

pub mod auth_link;
pub mod core;
pub mod exit;
pub mod impair;
pub mod pacer;
pub mod quic;
pub mod session;

pub use session::{run_client, ClientError, ClientOptions, ClientReport, EndKind, Transport};
