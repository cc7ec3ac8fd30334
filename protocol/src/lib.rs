//! # protocol — the hapticnet wire format
//!
//! **Codec choice.** The wire is the bincode *legacy* layout (fixed-width little-endian
//! integers, fields in declaration order, `u64` length prefixes, `u32` enum indices),
//! and this crate produces it with `wincode` 0.6 rather than with bincode itself or a
//! hand-written encoder. bincode is unmaintained (3.0.0 is an empty tombstone and
//! RUSTSEC-2025-0141 covers 1.x and 2.x), so it is only a dev-dependency here, pinned
//! at `=1.3.3`, to prove in `tests/bincode_compat.rs` that every message kind encodes
//! to exactly the bytes `bincode::serialize` gives for a serde mirror of it. wincode is
//! maintained, is built to write those same bytes, and did the job cleanly when we
//! tried it: it encodes into a caller's `&mut [u8]` without allocating (the 1 kHz
//! path), decodes from a slice with an exact-length mode, and refuses any length
//! prefix above a compile-time cap (here [`MAX_FIELD_BYTES`]) before allocating for
//! it. Two costs come with it. Its derive macros put `unsafe` code into this crate, and
//! it needs Rust 1.89, which nalgebra 0.35 in this workspace already needs too. Against
//! the first, a proptest feeds the decoder arbitrary and mutated bytes. The checks
//! wincode does not do are written by hand on top: magic, version and kind come first,
//! so a peer on another version is refused as such, and then finite floats, the axes
//! mask and the Welcome's config hash. Golden vectors pin the layout, so if wincode
//! ever has to go, a hand-written encoder can take its place without a wire change.
//!
//! The crate is sans-IO: pure encode/decode plus a little state (the anti-replay [`auth::ReplayWindow`]); no
//! sockets, no clocks. `docs/wire.md` specifies every byte, with golden vectors that
//! `tests/golden.rs` checks against both the encoder and the document itself.
//!
//! ```
//! use protocol::*;
//!
//! let packet = Packet::new(
//!     Header { sender: Sender::User1, session_id: 1, tick: 42, seq: 42, config_hash: 0x5eed },
//!     Message::Uplink(Uplink { x: [0.01, 0.0, 0.0], y: [0.5, 0.0, 0.0], scheme: Default::default(), flags: 0 }),
//! );
//! let mut buf = [0u8; UPLINK_LEN];
//! let n = encode_into(&packet, &mut buf)?;
//! assert_eq!(n, UPLINK_LEN);
//! let back = decode(&buf[..n])?;
//! assert_eq!(back, packet);
//! validate(&back.header, back.kind(), &Expect { session_id: 1, config_hash: 0x5eed })?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

pub mod auth;
mod codec;
pub mod convert;
pub mod cookie;
mod error;
mod hash;
mod message;
mod outbox;
#[cfg(feature = "quic")]
pub mod quic;
mod validate;

pub use codec::{decode, decode_header, encode, encode_into, encode_into_vec};
pub use error::{DecodeError, EncodeError};
pub use hash::{config_hash, fnv1a64, FNV_OFFSET_BASIS, FNV_PRIME};
pub use message::{
    Axes, DeviceCaps, Downlink, Header, HumanForceProfile, JitterSpec, Join, Leave, LeaveReason,
    Message, MessageKind, Packet, ProfileKind, Reject, RejectReason, Retry, SchemeData, SchemeSpec,
    Sender, SessionConfig, Slot, SlotRequest, SoftwareVersion, Start, TimingMode, Uplink, Welcome,
};
pub use outbox::Outbox;
pub use validate::{sender_allowed, validate, Expect, Refusal};

/// First 4 bytes of every packet.
pub const MAGIC: [u8; 4] = *b"HNET";

/// The protocol version this crate speaks (header bytes 4–5). Bytes 0–5 (magic and
/// version) keep their meaning in every version, so a peer can always tell.
pub const PROTOCOL_VERSION: u16 = 4;

/// Cap on every length-prefixed field (strings and the join token), bytes.
pub const MAX_FIELD_BYTES: usize = 256;

/// `xj_tick` value meaning "no sample from the other user yet".
pub const NO_TICK: u64 = u64::MAX;

/// How far ahead of sending Start the server sets `Start::start_unix_us`: 50 ms,
/// more than the receipt skew between two clients on this busy 2-core VM (measured
/// up to 20 ms) plus thread start-up and opening the recordings. Both clients start
/// their tick grid at that absolute instant, so their ticks run in phase whenever
/// each received Start.
pub const START_DELAY: std::time::Duration = std::time::Duration::from_millis(50);

/// Header length: magic 4 + version 2 + kind 1 + sender 1 + session id 8 + tick 8 +
/// seq 8 + config hash 8.
pub const HEADER_LEN: usize = 40;

/// Encoded [`HumanForceProfile`]: kind `u32` + 7 × 8-byte fields.
pub const PROFILE_LEN: usize = 4 + 7 * 8;

/// Encoded [`SessionConfig`] without the plant name's bytes: plant length prefix 8 +
/// period 8 + delay 4 + ke, be, k, b, ks 5 × 8 + axes 1 + timing 1 + duration 8 + two
/// profiles + jitter spec (u8 + f64 + u32 + u64 + u32) + scheme spec (u8 + f64).
pub const CONFIG_FIXED_LEN: usize =
    8 + 8 + 4 + 5 * 8 + 1 + 1 + 8 + 2 * PROFILE_LEN + JITTER_LEN + SCHEME_LEN;

/// Encoded [`SchemeSpec`]: kind u8, param f64.
pub const SCHEME_LEN: usize = 1 + 8;

/// Encoded [`SchemeData`]: 2 × 3 × f64 waves + 2 × 3 × f64 wave integrals + f64
/// `E_in`.
pub const SCHEME_DATA_LEN: usize = 24 + 24 + 24 + 24 + 8;

/// Encoded [`JitterSpec`]: kind u8, σ f64, max u32, seed u64, playout u32.
pub const JITTER_LEN: usize = 1 + 8 + 4 + 8 + 4;

/// Largest encoded [`SessionConfig`] (plant name of [`MAX_FIELD_BYTES`]).
pub const MAX_CONFIG_LEN: usize = CONFIG_FIXED_LEN + MAX_FIELD_BYTES;

/// Every [`Uplink`] packet: header + 3 × f64 `x` + 3 × f64 `y` + scheme data + u32
/// flags.
pub const UPLINK_LEN: usize = HEADER_LEN + 24 + 24 + SCHEME_DATA_LEN + 4;

/// Every [`Downlink`] packet: header + 3 × f64 `c` + 3 × f64 `xj` + u64 `xj_tick` +
/// scheme data + u32 flags.
pub const DOWNLINK_LEN: usize = HEADER_LEN + 24 + 24 + 8 + SCHEME_DATA_LEN + 4;

/// Every Heartbeat packet: the header alone.
pub const HEARTBEAT_LEN: usize = HEADER_LEN;

/// Every [`Start`] packet: header + u64 start tick + u8 timing mode + u64 start
/// instant (µs since the Unix epoch).
pub const START_LEN: usize = HEADER_LEN + 8 + 1 + 8;

/// Bytes of an address-verification cookie ([`cookie`], [`Retry`]).
pub const COOKIE_LEN: usize = 12;

/// Every [`Retry`] packet: header + the cookie. Smaller than the smallest [`Join`]
/// (header + 15 bytes), so an answer to an unverified address never outgrows the
/// request.
pub const RETRY_LEN: usize = HEADER_LEN + COOKIE_LEN;

/// Smallest [`Join`] packet: header + slot 1 + empty token (8) + version 6 + device
/// capabilities 32.
pub const MIN_JOIN_LEN: usize = HEADER_LEN + 1 + 8 + 6 + 32;

const _: () = assert!(RETRY_LEN <= MIN_JOIN_LEN);

/// Largest [`Join`] packet: header + slot 1 + token (8 + cap) + version 6 + device
/// capabilities 32.
pub const MAX_JOIN_LEN: usize = HEADER_LEN + 1 + 8 + MAX_FIELD_BYTES + 6 + 32;

/// Largest [`Welcome`] packet: header + slot 1 + largest config.
pub const MAX_WELCOME_LEN: usize = HEADER_LEN + 1 + MAX_CONFIG_LEN;

/// Largest [`Leave`] or [`Reject`] packet: header + reason 4 + text (8 + cap).
pub const MAX_LEAVE_LEN: usize = HEADER_LEN + 4 + 8 + MAX_FIELD_BYTES;

/// Largest packet of any kind; a receive buffer of this size holds every valid packet.
pub const MAX_PACKET_LEN: usize = {
    let mut m = MAX_WELCOME_LEN;
    let others = [
        MAX_JOIN_LEN,
        MAX_LEAVE_LEN,
        UPLINK_LEN,
        DOWNLINK_LEN,
        START_LEN,
    ];
    let mut i = 0;
    while i < others.len() {
        if others[i] > m {
            m = others[i];
        }
        i += 1;
    }
    m
};
