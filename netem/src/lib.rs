//! `netem`: a sans-IO, seeded, deterministic link impairment model with Linux
//! netem's semantics, and a UDP proxy built on it.
//!
//! ```
//! use netem::{Link, NetemConfig};
//!
//! let cfg: NetemConfig = "delay 10ms 2ms 25% distribution normal loss 1%".parse().unwrap();
//! let mut link: Link<Vec<u8>> = Link::new(cfg, 42);
//! link.enqueue(0, b"hello".to_vec());
//! assert!(link.poll(1_000_000).is_none()); // not due after 1 ms
//! while let Some(t) = link.next_deadline() {
//!     let d = link.poll(t).unwrap();
//!     assert_eq!(d.packet, b"hello");
//! }
//! ```
//!
//! - [`NetemConfig`]: the parameters, parsed from and printed as netem syntax.
//! - [`Link`]: one direction; `enqueue(now, packet)`, `poll(now)`,
//!   `next_deadline()`, an event log and [`LinkStats`]. Times are ns since an
//!   epoch of the caller's choice; nothing reads a clock.
//! - [`proxy`] (feature `proxy`, on by default): a UDP proxy applying one link
//!   per direction.
//!
//! `docs/netem.md` in the repository describes the syntax, the semantics and
//! where they differ from Linux netem.

#![warn(missing_docs)]

pub mod config;
pub mod dist;
pub mod link;
pub mod parse;
#[cfg(feature = "proxy")]
pub mod proxy;
mod rng;
pub mod stats;

pub use config::{
    Chance, ConfigError, Delay, Distribution, Loss, NetemConfig, Percent, Rate, Reorder, TimeSpec,
};
pub use link::{Delivered, Event, EventKind, Link, Packet, TimeNs};
pub use parse::ParseError;
pub use stats::{DropReason, LinkStats};
