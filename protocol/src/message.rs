//! The message types: header, session messages, the 1 kHz uplink/downlink, and the
//! session configuration they carry.
//!
//! Field order in every `struct` below is the wire order (bincode legacy layout), so
//! reordering, inserting or retyping a field is a wire change: it needs a new
//! [`PROTOCOL_VERSION`](crate::PROTOCOL_VERSION), new golden vectors and a new
//! `docs/wire.md`.

use wincode::{SchemaRead, SchemaWrite};

/// Who sent a packet (header byte 7): the server or one of the two user slots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sender {
    /// The shared virtual-environment server (code 0).
    Server,
    /// The client in slot 1 (code 1).
    User1,
    /// The client in slot 2 (code 2).
    User2,
}

impl Sender {
    /// The wire code: 0 server, 1 user 1, 2 user 2.
    pub const fn code(self) -> u8 {
        match self {
            Sender::Server => 0,
            Sender::User1 => 1,
            Sender::User2 => 2,
        }
    }

    /// The sender with wire code `code`, or `None` for any other byte.
    pub const fn from_code(code: u8) -> Option<Sender> {
        match code {
            0 => Some(Sender::Server),
            1 => Some(Sender::User1),
            2 => Some(Sender::User2),
            _ => None,
        }
    }

    /// The user slot, or `None` for the server.
    pub const fn slot(self) -> Option<Slot> {
        match self {
            Sender::Server => None,
            Sender::User1 => Some(Slot::One),
            Sender::User2 => Some(Slot::Two),
        }
    }
}

/// One of the two user slots (wire: `u8`, 1 or 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, SchemaWrite, SchemaRead)]
#[wincode(tag_encoding = "u8")]
pub enum Slot {
    /// Slot 1 (user 1), code 1.
    #[wincode(tag = 1)]
    One,
    /// Slot 2 (user 2), code 2.
    #[wincode(tag = 2)]
    Two,
}

impl Slot {
    /// The wire code, 1 or 2.
    pub const fn code(self) -> u8 {
        match self {
            Slot::One => 1,
            Slot::Two => 2,
        }
    }

    /// Array index of this user: 0 for slot 1, 1 for slot 2 (as in
    /// [`SessionConfig::profiles`]).
    pub const fn index(self) -> usize {
        match self {
            Slot::One => 0,
            Slot::Two => 1,
        }
    }

    /// The header sender code this slot's client uses.
    pub const fn sender(self) -> Sender {
        match self {
            Slot::One => Sender::User1,
            Slot::Two => Sender::User2,
        }
    }

    /// The other user's slot.
    pub const fn other(self) -> Slot {
        match self {
            Slot::One => Slot::Two,
            Slot::Two => Slot::One,
        }
    }
}

/// The slot a client asks for in [`Join`] (wire: `u8`, 0 any, 1, 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, SchemaWrite, SchemaRead)]
#[wincode(tag_encoding = "u8")]
pub enum SlotRequest {
    /// Any free slot (code 0).
    Any,
    /// Slot 1 only (code 1).
    One,
    /// Slot 2 only (code 2).
    Two,
}

/// How the server paces ticks (wire: `u8`, 0 lockstep, 1 realtime).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, SchemaWrite, SchemaRead)]
#[wincode(tag_encoding = "u8")]
pub enum TimingMode {
    /// Tick n+1 starts only when every packet of tick n has arrived (code 0).
    Lockstep,
    /// Ticks run on the wall clock at `period_s`; late data is held (code 1).
    Realtime,
}

/// Active-axis bit mask (wire: `u8`; bit 0 x, bit 1 y, bit 2 z, bits 3–7 must be 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, SchemaWrite, SchemaRead)]
pub struct Axes(pub u8);

impl Axes {
    /// Only the x axis.
    pub const X: Axes = Axes(0b001);
    /// Only the y axis.
    pub const Y: Axes = Axes(0b010);
    /// Only the z axis.
    pub const Z: Axes = Axes(0b100);
    /// All three axes.
    pub const XYZ: Axes = Axes(0b111);
    /// The bits that may be set.
    pub const VALID_BITS: u8 = 0b111;

    /// The mask with axis `i` (0 x, 1 y, 2 z) active where `active[i]`.
    pub const fn from_bools(active: [bool; 3]) -> Axes {
        Axes((active[0] as u8) | ((active[1] as u8) << 1) | ((active[2] as u8) << 2))
    }

    /// `[x, y, z]` activity.
    pub const fn to_bools(self) -> [bool; 3] {
        [self.0 & 1 != 0, self.0 & 2 != 0, self.0 & 4 != 0]
    }

    /// True when axis `i` (0 x, 1 y, 2 z) is active; false for `i > 2`.
    pub const fn contains(self, i: usize) -> bool {
        i < 3 && self.0 & (1 << i) != 0
    }

    /// True when no bit outside [`Axes::VALID_BITS`] is set.
    pub const fn is_valid(self) -> bool {
        self.0 & !Self::VALID_BITS == 0
    }
}

/// A client's software version, reported in [`Join`] (wire: three `u16`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, SchemaWrite, SchemaRead)]
pub struct SoftwareVersion {
    /// Major version.
    pub major: u16,
    /// Minor version.
    pub minor: u16,
    /// Patch version.
    pub patch: u16,
}

/// Parses a decimal `u16` at compile time (the `CARGO_PKG_VERSION_*` parts).
const fn parse_u16(s: &str) -> u16 {
    let b = s.as_bytes();
    let mut v: u16 = 0;
    let mut i = 0;
    while i < b.len() {
        v = v * 10 + (b[i] - b'0') as u16;
        i += 1;
    }
    v
}

impl SoftwareVersion {
    /// The version of this crate, i.e. of the hapticnet workspace (all crates share
    /// one version), for clients to report in [`Join`].
    pub const CURRENT: SoftwareVersion = SoftwareVersion {
        major: parse_u16(env!("CARGO_PKG_VERSION_MAJOR")),
        minor: parse_u16(env!("CARGO_PKG_VERSION_MINOR")),
        patch: parse_u16(env!("CARGO_PKG_VERSION_PATCH")),
    };

    /// `major.minor.patch`.
    pub const fn new(major: u16, minor: u16, patch: u16) -> SoftwareVersion {
        SoftwareVersion {
            major,
            minor,
            patch,
        }
    }
}

/// Which human force law a [`HumanForceProfile`] describes (wire: `u32` enum index).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, SchemaWrite, SchemaRead)]
pub enum ProfileKind {
    /// `amplitude_n` from `start_tick` on, 0 before (code 0).
    Step,
    /// `slope_n_per_s · (n − start_tick) · T` from `start_tick` on (code 1).
    Ramp,
    /// `amplitude_n · sin(2π · freq_hz · n · T + phase_rad)` (code 2).
    Sine,
    /// Per-tick samples from a CSV file each client reads locally; the config pins its
    /// content by `csv_hash` and `csv_samples` (code 3).
    Csv,
}

/// The human force `R_i[n]` of one user. Fields a kind does not use should be 0 (they
/// still enter the [config hash](crate::config_hash)).
#[derive(Debug, Clone, Copy, PartialEq, SchemaWrite, SchemaRead)]
pub struct HumanForceProfile {
    /// The force law.
    pub kind: ProfileKind,
    /// Step height or sine amplitude, N.
    pub amplitude_n: f64,
    /// First tick of a step or ramp.
    pub start_tick: u64,
    /// Ramp slope, N/s.
    pub slope_n_per_s: f64,
    /// Sine frequency, Hz.
    pub freq_hz: f64,
    /// Sine phase, rad.
    pub phase_rad: f64,
    /// For [`ProfileKind::Csv`]: 64-bit content hash of the CSV file (the application
    /// chooses the hash; [`fnv1a64`](crate::fnv1a64) of the file bytes is the suggested
    /// one), 0 otherwise.
    pub csv_hash: u64,
    /// For [`ProfileKind::Csv`]: number of samples in the file, 0 otherwise.
    pub csv_samples: u64,
}

impl HumanForceProfile {
    const ZERO: HumanForceProfile = HumanForceProfile {
        kind: ProfileKind::Step,
        amplitude_n: 0.0,
        start_tick: 0,
        slope_n_per_s: 0.0,
        freq_hz: 0.0,
        phase_rad: 0.0,
        csv_hash: 0,
        csv_samples: 0,
    };

    /// A step of `amplitude_n` N starting at `start_tick`.
    pub const fn step(amplitude_n: f64, start_tick: u64) -> HumanForceProfile {
        HumanForceProfile {
            amplitude_n,
            start_tick,
            ..Self::ZERO
        }
    }

    /// A ramp of `slope_n_per_s` N/s starting at `start_tick`.
    pub const fn ramp(slope_n_per_s: f64, start_tick: u64) -> HumanForceProfile {
        HumanForceProfile {
            kind: ProfileKind::Ramp,
            slope_n_per_s,
            start_tick,
            ..Self::ZERO
        }
    }

    /// A sine of `amplitude_n` N, `freq_hz` Hz and phase `phase_rad`.
    pub const fn sine(amplitude_n: f64, freq_hz: f64, phase_rad: f64) -> HumanForceProfile {
        HumanForceProfile {
            kind: ProfileKind::Sine,
            amplitude_n,
            freq_hz,
            phase_rad,
            ..Self::ZERO
        }
    }

    /// Samples from a local CSV file with content hash `csv_hash` and `csv_samples`
    /// samples.
    pub const fn csv(csv_hash: u64, csv_samples: u64) -> HumanForceProfile {
        HumanForceProfile {
            kind: ProfileKind::Csv,
            csv_hash,
            csv_samples,
            ..Self::ZERO
        }
    }
}

/// Everything both clients must agree on for a run. The server is the source; it sends
/// this in [`Welcome`], and every later packet carries its
/// [`config_hash`](crate::config_hash) in the header.
#[derive(Debug, Clone, PartialEq, SchemaWrite, SchemaRead)]
pub struct SessionConfig {
    /// Device plant: `"thesis-x"`, `"derived-y"`, `"first-order"`, … or a user transfer
    /// function `"tf:NUM/DEN"`. UTF-8, at most [`MAX_FIELD_BYTES`](crate::MAX_FIELD_BYTES)
    /// bytes; the protocol does not interpret it.
    pub plant: String,
    /// Sample period T, s.
    pub period_s: f64,
    /// One-way network delay the run models, ticks.
    pub delay_ticks: u32,
    /// Virtual-coupling spring Ke, N/m.
    pub ke: f64,
    /// Virtual-coupling damper be, N·s/m.
    pub be: f64,
    /// Shared-VE spring k, N/m.
    pub k: f64,
    /// Shared-VE damper b, N·s/m.
    pub b: f64,
    /// Plant input gain Ks.
    pub ks: f64,
    /// Active axes.
    pub axes: Axes,
    /// Tick pacing.
    pub timing: TimingMode,
    /// Length of the run, ticks.
    pub duration_ticks: u64,
    /// Human force profile of user 1 (index 0) and user 2 (index 1).
    pub profiles: [HumanForceProfile; 2],
    /// Tick-domain jitter the server applies to relayed velocities.
    pub jitter: JitterSpec,
    /// The scheme on the cross path (`sim::netloop::scheme`, `docs/schemes.md`).
    pub scheme: SchemeSpec,
}

/// The cross-path scheme, 9 bytes: `kind` 0 raw (then `param` must be 0), 1 wave
/// (`param` = wave impedance b, N·s/m), 2 TDPA with the instant controller, 3 TDPA
/// with the rate-bounded controller (`param` = the controller's α bound, N·s/m, for
/// both).
#[derive(Debug, Clone, Copy, PartialEq, Default, SchemaWrite, SchemaRead)]
pub struct SchemeSpec {
    /// 0 raw, 1 wave, 2 tdpa (instant controller), 3 tdpa (rate-bounded controller).
    pub kind: u8,
    /// Wave impedance b or TDPA α bound, N·s/m; 0 for raw.
    pub param: f64,
}

impl SchemeSpec {
    /// The raw scheme (the thesis's loop).
    pub const RAW: SchemeSpec = SchemeSpec {
        kind: 0,
        param: 0.0,
    };
}

/// What the cross-path scheme sends with a velocity sample (all 0 for raw), 104
/// bytes: the Uplink carries the sender's, the Downlink relays the other user's of
/// the same tick as `xj`.
#[derive(Debug, Clone, Copy, PartialEq, Default, SchemaWrite, SchemaRead)]
pub struct SchemeData {
    /// Wave: the forward wave `u` of the channel this user sends on, √W per axis.
    pub wave_u: [f64; 3],
    /// Wave: the return wave `v` of the channel this user receives on, √W per axis.
    pub wave_v: [f64; 3],
    /// Wave: the sender's running integral `U = T·Σ u` of the forward waves it sent,
    /// through this sample, √W·s per axis (the receiver's drift correction,
    /// `sim::netloop::scheme::wave_drift`; new in version 4).
    pub wave_u_int: [f64; 3],
    /// Wave: the sender's running integral `V = T·Σ v` of the return waves it sent,
    /// √W·s per axis (new in version 4).
    pub wave_v_int: [f64; 3],
    /// TDPA: the sender's `E_in` through its previous tick, J.
    pub e_in_j: f64,
}

/// Tick-domain jitter of the relayed velocity (`sim::netloop::jitter`), 25 bytes.
/// `kind` 0 means none (every other field must then be 0).
#[derive(Debug, Clone, Copy, PartialEq, SchemaWrite, SchemaRead)]
pub struct JitterSpec {
    /// 0 none, 1 uniform on {0..max_ticks}, 2 half-normal (σ, capped at max_ticks).
    pub kind: u8,
    /// Half-normal σ, ticks (0 otherwise).
    pub sigma_ticks: f64,
    /// Largest extra delay, ticks.
    pub max_ticks: u32,
    /// Seed of the draws.
    pub seed: u64,
    /// Playout delay D, ticks; 0 = hold-last.
    pub playout_ticks: u32,
}

impl JitterSpec {
    /// No jitter.
    pub const NONE: JitterSpec = JitterSpec {
        kind: 0,
        sigma_ticks: 0.0,
        max_ticks: 0,
        seed: 0,
        playout_ticks: 0,
    };
}

/// Common header of every packet (40 bytes on the wire; see [`HEADER_LEN`](crate::HEADER_LEN)).
/// The magic, protocol version and message kind are implied: the encoder writes
/// [`MAGIC`](crate::MAGIC), [`PROTOCOL_VERSION`](crate::PROTOCOL_VERSION) and the
/// [`Message`]'s kind, and the decoder checks them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Header {
    /// Who sent the packet.
    pub sender: Sender,
    /// Session the packet belongs to. In [`Join`], the requested session (0 = the
    /// server's default session); in [`Welcome`], the assigned one.
    pub session_id: u64,
    /// The sender's tick. For [`Uplink`] it is the tick `n` of `X_i[n]`, `Y_i[n]`; for
    /// [`Downlink`] the server tick of `C_i`; otherwise the sender's current tick.
    pub tick: u64,
    /// Per-sender sequence number, +1 for every packet the sender sends in the session.
    pub seq: u64,
    /// [`config_hash`](crate::config_hash) of the session's config; 0 in a [`Join`] from a
    /// client that does not know it yet.
    pub config_hash: u64,
}

/// Client → server: ask for a slot in a session. The requested session id is the
/// header's `session_id` (0 = join or create the default session).
#[derive(Debug, Clone, PartialEq, Eq, SchemaWrite, SchemaRead)]
pub struct Join {
    /// The slot wanted.
    pub requested_slot: SlotRequest,
    /// Join token / shared secret, at most [`MAX_FIELD_BYTES`](crate::MAX_FIELD_BYTES)
    /// bytes; may be empty.
    pub token: Vec<u8>,
    /// The client's software version (informational).
    pub client_version: SoftwareVersion,
    /// What the client's device can do; the server refuses a session coupling
    /// stiffer than `max_stiffness_n_per_m` (`docs/devices.md`).
    pub device: DeviceCaps,
}

/// A device's capabilities as a [`Join`] announces them (wire: four `f64`), the
/// nominal values of `sim::device::DeviceInfo`.
#[derive(Debug, Clone, Copy, PartialEq, SchemaWrite, SchemaRead)]
pub struct DeviceCaps {
    /// Largest force per axis, N.
    pub max_force_n: f64,
    /// Largest stable wall stiffness at the nominal rate, N/m.
    pub max_stiffness_n_per_m: f64,
    /// Largest stable wall damping at the nominal rate, N·s/m.
    pub max_damping_n_s_per_m: f64,
    /// Nominal update rate, Hz.
    pub nominal_rate_hz: f64,
}

impl Eq for DeviceCaps {}

impl DeviceCaps {
    /// The capabilities in `info`.
    pub fn of(info: &sim::device::DeviceInfo) -> DeviceCaps {
        DeviceCaps {
            max_force_n: info.max_force_n,
            max_stiffness_n_per_m: info.max_stiffness_n_per_m,
            max_damping_n_s_per_m: info.max_damping_n_s_per_m,
            nominal_rate_hz: info.nominal_rate_hz,
        }
    }

    /// The simulated PHANToM Premium 1.5 at OpenHaptics' 1 kHz, computed once
    /// (`sim::device::simulated::phantom_info`): what `hapticnet client` announces
    /// by default.
    pub fn phantom() -> DeviceCaps {
        static CAPS: std::sync::OnceLock<DeviceCaps> = std::sync::OnceLock::new();
        *CAPS.get_or_init(|| {
            DeviceCaps::of(&sim::device::simulated::phantom_info(
                sim::device::info::PHANTOM_NOMINAL_RATE_HZ,
            ))
        })
    }
}

/// Server → client: the join succeeded. The assigned session id is the header's
/// `session_id`, and the header's `config_hash` must equal `config_hash(&config)`.
#[derive(Debug, Clone, PartialEq, SchemaWrite, SchemaRead)]
pub struct Welcome {
    /// The slot assigned.
    pub slot: Slot,
    /// The full configuration of the session.
    pub config: SessionConfig,
}

/// Server → both clients, once both slots are filled: the run begins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, SchemaWrite, SchemaRead)]
pub struct Start {
    /// First tick of the run.
    pub start_tick: u64,
    /// Tick pacing (same as the config's).
    pub timing: TimingMode,
    /// Wall-clock instant of `start_tick` in real-time mode, µs since the Unix epoch
    /// (0 in lockstep). Both clients start their tick grid at this instant of their
    /// own system clock: exact on one host, as good as the hosts' clock sync (NTP,
    /// PTP) across hosts. The server sets it [`crate::START_DELAY`] ahead.
    pub start_unix_us: u64,
}

/// Why a peer leaves (wire: `u32` enum index).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, SchemaWrite, SchemaRead)]
pub enum LeaveReason {
    /// The run reached `duration_ticks` (code 0).
    Done,
    /// The user or operator quit (code 1).
    Quit,
    /// The other side stopped answering (code 2).
    Timeout,
    /// The server is shutting down (code 3).
    Shutdown,
    /// The run was stopped for safety, e.g. diverging forces (code 4).
    SafetyStop,
    /// Any other error; see the text (code 5).
    Error,
}

/// Either direction: the sender leaves the session.
#[derive(Debug, Clone, PartialEq, Eq, SchemaWrite, SchemaRead)]
pub struct Leave {
    /// Why.
    pub reason: LeaveReason,
    /// Optional human-readable detail ("" = none), UTF-8, at most
    /// [`MAX_FIELD_BYTES`](crate::MAX_FIELD_BYTES) bytes.
    pub text: String,
}

/// Why the server refuses a client (wire: `u32` enum index).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, SchemaWrite, SchemaRead)]
pub enum RejectReason {
    /// The client's config hash differs from the session's (code 0).
    ConfigMismatch,
    /// The requested slot is already taken (code 1).
    SlotTaken,
    /// Both slots are taken (code 2).
    SessionFull,
    /// The client speaks another protocol version (code 3).
    BadVersion,
    /// The join token was refused (code 4).
    Unauthorized,
    /// No such session (code 5).
    UnknownSession,
    /// The packet could not be decoded or was not expected from this sender (code 6).
    Malformed,
    /// The session's coupling is stiffer than the joining device renders stably
    /// (code 7).
    DeviceLimit,
}

/// Server → client: the client's request is refused.
#[derive(Debug, Clone, PartialEq, Eq, SchemaWrite, SchemaRead)]
pub struct Reject {
    /// Why, as a code a program can act on.
    pub reason: RejectReason,
    /// Human-readable detail, UTF-8, at most [`MAX_FIELD_BYTES`](crate::MAX_FIELD_BYTES)
    /// bytes.
    pub text: String,
}

/// Server → client: the answer to a Join from an address the server has not verified
/// yet (a Join without a valid cookie). The client sends its Join again with this
/// cookie at the end of the Join's token ([`crate::cookie`]); only that Join gets a
/// Welcome or a Reject. The server keeps no state for it, and a Retry (52 bytes) is
/// smaller than any Join (55 bytes or more), so a spoofed Join reflects fewer bytes
/// than it costs (DTLS HelloVerifyRequest, QUIC Retry).
#[derive(Debug, Clone, Copy, PartialEq, Eq, SchemaWrite, SchemaRead)]
pub struct Retry {
    /// The address-verification cookie, opaque to the client.
    pub cookie: [u8; crate::COOKIE_LEN],
}

/// Client → server, every tick: the client's state at the header's tick `n`.
#[derive(Debug, Clone, Copy, PartialEq, Default, SchemaWrite, SchemaRead)]
pub struct Uplink {
    /// Device velocity `X_i[n]`, m/s, axes x, y, z (inactive axes 0).
    pub x: [f64; 3],
    /// Coupling force `Y_i[n]`, N, axes x, y, z (inactive axes 0).
    pub y: [f64; 3],
    /// What the scheme sends with `X_i[n]` (all 0 for raw).
    pub scheme: SchemeData,
    /// Application flag bits.
    pub flags: u32,
}

/// Server → client, every tick: the VE's answer at the header's tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, SchemaWrite, SchemaRead)]
pub struct Downlink {
    /// VE force `C_i`, N, axes x, y, z (inactive axes 0).
    pub c: [f64; 3],
    /// The other user's velocity `X_j`, m/s, axes x, y, z.
    pub xj: [f64; 3],
    /// The other user's tick that `xj` belongs to, or [`NO_TICK`](crate::NO_TICK) when
    /// the server has no sample from them yet (then `xj` is 0).
    pub xj_tick: u64,
    /// What the scheme sent with that sample (all 0 for raw, or with no sample).
    pub schemej: SchemeData,
    /// Application flag bits; bits 16..=31 are the force's age
    /// ([`Downlink::c_age_ticks`]).
    pub flags: u32,
}

/// Shift of the force's age in [`Downlink::flags`] (bits 16..=31).
pub const DOWNLINK_C_AGE_SHIFT: u32 = 16;

impl Downlink {
    /// The age of `c` in VE ticks: `c` is the VE force of VE tick `tick − age`, where
    /// `tick` is the header's (a lockstep server's downlink delay line, issue #14;
    /// 0 without one).
    pub fn c_age_ticks(&self) -> u64 {
        u64::from(self.flags >> DOWNLINK_C_AGE_SHIFT)
    }

    /// `flags` with the force's age set to `age` ticks (at most 65 535; larger is
    /// clamped, beyond any supported delay).
    pub fn with_c_age(flags: u32, age: usize) -> u32 {
        let a = age.min(0xffff) as u32;
        (flags & 0xffff) | (a << DOWNLINK_C_AGE_SHIFT)
    }
}

/// The message kind, header byte 6.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MessageKind {
    /// [`Join`], code 0x01.
    Join,
    /// [`Welcome`], code 0x02.
    Welcome,
    /// [`Start`], code 0x03.
    Start,
    /// [`Leave`], code 0x04.
    Leave,
    /// Heartbeat (empty body), code 0x05.
    Heartbeat,
    /// [`Reject`], code 0x06.
    Reject,
    /// [`Retry`], code 0x07.
    Retry,
    /// [`Uplink`], code 0x10.
    Uplink,
    /// [`Downlink`], code 0x11.
    Downlink,
}

impl MessageKind {
    /// Every kind, in code order.
    pub const ALL: [MessageKind; 9] = [
        MessageKind::Join,
        MessageKind::Welcome,
        MessageKind::Start,
        MessageKind::Leave,
        MessageKind::Heartbeat,
        MessageKind::Reject,
        MessageKind::Retry,
        MessageKind::Uplink,
        MessageKind::Downlink,
    ];

    /// The wire code.
    pub const fn code(self) -> u8 {
        match self {
            MessageKind::Join => 0x01,
            MessageKind::Welcome => 0x02,
            MessageKind::Start => 0x03,
            MessageKind::Leave => 0x04,
            MessageKind::Heartbeat => 0x05,
            MessageKind::Reject => 0x06,
            MessageKind::Retry => 0x07,
            MessageKind::Uplink => 0x10,
            MessageKind::Downlink => 0x11,
        }
    }

    /// The kind with wire code `code`, or `None`.
    pub const fn from_code(code: u8) -> Option<MessageKind> {
        match code {
            0x01 => Some(MessageKind::Join),
            0x02 => Some(MessageKind::Welcome),
            0x03 => Some(MessageKind::Start),
            0x04 => Some(MessageKind::Leave),
            0x05 => Some(MessageKind::Heartbeat),
            0x06 => Some(MessageKind::Reject),
            0x07 => Some(MessageKind::Retry),
            0x10 => Some(MessageKind::Uplink),
            0x11 => Some(MessageKind::Downlink),
            _ => None,
        }
    }

    /// Lower-case name, as used for the golden-vector files (`join`, `uplink`, …).
    pub const fn name(self) -> &'static str {
        match self {
            MessageKind::Join => "join",
            MessageKind::Welcome => "welcome",
            MessageKind::Start => "start",
            MessageKind::Leave => "leave",
            MessageKind::Heartbeat => "heartbeat",
            MessageKind::Reject => "reject",
            MessageKind::Retry => "retry",
            MessageKind::Uplink => "uplink",
            MessageKind::Downlink => "downlink",
        }
    }

    /// The packet length when it is the same for every packet of this kind.
    pub const fn fixed_len(self) -> Option<usize> {
        match self {
            MessageKind::Heartbeat => Some(crate::HEARTBEAT_LEN),
            MessageKind::Start => Some(crate::START_LEN),
            MessageKind::Uplink => Some(crate::UPLINK_LEN),
            MessageKind::Downlink => Some(crate::DOWNLINK_LEN),
            MessageKind::Retry => Some(crate::RETRY_LEN),
            MessageKind::Join | MessageKind::Welcome | MessageKind::Leave | MessageKind::Reject => {
                None
            }
        }
    }
}

/// The body of a packet.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    /// See [`Join`].
    Join(Join),
    /// See [`Welcome`].
    Welcome(Welcome),
    /// See [`Start`].
    Start(Start),
    /// See [`Leave`].
    Leave(Leave),
    /// Keep-alive with no body; the header's tick and seq are its content.
    Heartbeat,
    /// See [`Reject`].
    Reject(Reject),
    /// See [`Retry`].
    Retry(Retry),
    /// See [`Uplink`].
    Uplink(Uplink),
    /// See [`Downlink`].
    Downlink(Downlink),
}

impl Message {
    /// The kind code this message is sent with.
    pub const fn kind(&self) -> MessageKind {
        match self {
            Message::Join(_) => MessageKind::Join,
            Message::Welcome(_) => MessageKind::Welcome,
            Message::Start(_) => MessageKind::Start,
            Message::Leave(_) => MessageKind::Leave,
            Message::Heartbeat => MessageKind::Heartbeat,
            Message::Reject(_) => MessageKind::Reject,
            Message::Retry(_) => MessageKind::Retry,
            Message::Uplink(_) => MessageKind::Uplink,
            Message::Downlink(_) => MessageKind::Downlink,
        }
    }
}

/// One datagram: header plus message.
#[derive(Debug, Clone, PartialEq)]
pub struct Packet {
    /// The common header.
    pub header: Header,
    /// The body.
    pub message: Message,
}

impl Packet {
    /// A packet of `message` with `header`.
    pub const fn new(header: Header, message: Message) -> Packet {
        Packet { header, message }
    }

    /// The message kind.
    pub const fn kind(&self) -> MessageKind {
        self.message.kind()
    }

    /// Exact number of bytes [`encode_into`](crate::encode_into) writes for this packet.
    pub fn encoded_len(&self) -> usize {
        crate::codec::encoded_len(self)
    }
}
