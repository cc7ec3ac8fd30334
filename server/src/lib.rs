//! # server — the shared virtual environment
//!
//! [`session`] is the sans-IO state machine of one session (join, VE ticks, relay,
//! timeouts); [`auth_gate`] the sans-IO packet authentication (handshake, per-slot
//! keys, replay windows, NAT rebinding); [`net`] is the thin tokio shell that moves
//! datagrams and time.

pub mod auth_gate;
pub mod net;
pub mod session;

pub use net::{serve, ServerOptions, ServerStats};
