//! # server — the shared virtual environment
//!
//! [`session`] is the sans-IO state machine of one session (join, VE ticks, relay,
//! timeouts); [`net`] is the thin tokio shell that moves datagrams and time.

pub mod net;
pub mod session;

pub use net::{serve, ServerOptions, ServerStats};
