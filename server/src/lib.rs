//! # server — the shared virtual environment
//!
//! [`session`] is the sans-IO state machine of one session (join, VE ticks, relay,
//! timeouts); [`auth_gate`] the sans-IO packet authentication (handshake, per-slot
//! keys, replay windows, NAT rebinding); [`verify`] the address-verification cookie
//! of Joins (a Retry round trip before any other answer); [`ended`] the sessions that
//! ended, still remembered, so that a Join retransmitted across a session's end gets
//! its Leave again instead of a second session; [`net`] holds the server's state
//! between datagrams (driven with `now`, no socket: its join tests run it sans-IO) and
//! the thin tokio loop that moves datagrams and time; [`quic`] carries the same
//! datagrams over QUIC (TLS 1.3).

pub mod auth_gate;
pub mod device_check;
pub mod ended;
pub mod force_path;
pub mod net;
pub mod quic;
pub mod session;
pub mod verify;

pub use net::{serve, ServerOptions, ServerStats};
pub use quic::{serve_quic, ServerCert};
