//! # server — the shared virtual environment
//!
//! [`session`] is the sans-IO state machine of one session (join, VE ticks, relay,
//! timeouts); [`auth_gate`] the sans-IO packet authentication (handshake, per-slot
//! keys, replay windows, NAT rebinding); [`verify`] the address-verification cookie
//! of Joins (a Retry round trip before any other answer); [`net`] is the thin tokio shell that moves
//! datagrams and time; [`quic`] carries the same datagrams over QUIC (TLS 1.3).

pub mod auth_gate;
pub mod device_check;
pub mod force_path;
pub mod net;
pub mod quic;
pub mod session;
pub mod verify;

pub use net::{serve, ServerOptions, ServerStats};
pub use quic::{serve_quic, ServerCert};
