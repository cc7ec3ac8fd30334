//! Shared by the integration tests: one sample packet per kind (the golden vectors),
//! serde mirrors of the wire layout for bincode 1.3.3, and proptest strategies.

#![allow(dead_code)]

use proptest::prelude::*;
use protocol::*;
use serde::Serialize;

// ---------------------------------------------------------------------------------
// Sample packets: the golden vectors of tests/golden/*.hex and docs/wire.md.
// ---------------------------------------------------------------------------------

/// The session config of the samples.
pub fn sample_config() -> SessionConfig {
    SessionConfig {
        scheme: Default::default(),
        plant: "thesis-x".into(),
        period_s: 0.001,
        delay_ticks: 1,
        ke: 50.0,
        be: 0.5,
        k: 100.0,
        b: 0.25,
        ks: 1.0,
        axes: Axes::X,
        timing: TimingMode::Realtime,
        duration_ticks: 5000,
        profiles: [
            HumanForceProfile::step(1.0, 100),
            HumanForceProfile::csv(0x0123_4567_89ab_cdef, 5000),
        ],
        jitter: JitterSpec {
            kind: 1,
            sigma_ticks: 0.0,
            max_ticks: 3,
            seed: 7,
            playout_ticks: 4,
        },
    }
}

fn h(sender: Sender, session_id: u64, tick: u64, seq: u64, config_hash: u64) -> Header {
    Header {
        sender,
        session_id,
        tick,
        seq,
        config_hash,
    }
}

/// One sample packet of `kind`.
pub fn sample(kind: MessageKind) -> Packet {
    let hash = config_hash(&sample_config());
    match kind {
        MessageKind::Join => Packet::new(
            h(Sender::User1, 0, 0, 0, 0),
            Message::Join(Join {
                requested_slot: SlotRequest::Any,
                token: b"secret".to_vec(),
                client_version: SoftwareVersion::new(0, 1, 0),
                device: DeviceCaps {
                    max_force_n: 8.5,
                    max_stiffness_n_per_m: 141096.0,
                    max_damping_n_s_per_m: 70.5,
                    nominal_rate_hz: 1000.0,
                },
            }),
        ),
        MessageKind::Welcome => Packet::new(
            h(Sender::Server, 1, 0, 0, hash),
            Message::Welcome(Welcome {
                slot: Slot::One,
                config: sample_config(),
            }),
        ),
        MessageKind::Start => Packet::new(
            h(Sender::Server, 1, 0, 1, hash),
            Message::Start(Start {
                start_tick: 100,
                timing: TimingMode::Realtime,
                start_unix_us: 1_797_164_130_303_438,
            }),
        ),
        MessageKind::Leave => Packet::new(
            h(Sender::User2, 1, 5000, 5001, hash),
            Message::Leave(Leave {
                reason: LeaveReason::Done,
                text: "run complete".into(),
            }),
        ),
        MessageKind::Heartbeat => {
            Packet::new(h(Sender::User1, 1, 17, 18, hash), Message::Heartbeat)
        }
        MessageKind::Reject => Packet::new(
            h(Sender::Server, 1, 0, 2, hash),
            Message::Reject(Reject {
                reason: RejectReason::SlotTaken,
                text: "slot 1 is taken".into(),
            }),
        ),
        MessageKind::Retry => Packet::new(
            h(Sender::Server, 1, 0, 0, 0),
            Message::Retry(Retry {
                cookie: [
                    0xc0, 0x0c, 0x1e, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09,
                ],
            }),
        ),
        MessageKind::Uplink => Packet::new(
            h(Sender::User1, 1, 1234, 1236, hash),
            Message::Uplink(Uplink {
                scheme: Default::default(),
                x: [0.0125, 0.0, 0.0],
                y: [-0.75, 0.0, 0.0],
                flags: 0,
            }),
        ),
        MessageKind::Downlink => Packet::new(
            h(Sender::Server, 1, 1234, 1240, hash),
            Message::Downlink(Downlink {
                schemej: Default::default(),
                c: [1.5, 0.0, 0.0],
                xj: [-0.01, 0.0, 0.0],
                xj_tick: 1233,
                flags: 0x4,
            }),
        ),
    }
}

// ---------------------------------------------------------------------------------
// Hex helpers.
// ---------------------------------------------------------------------------------

/// Lower-case hex, 16 space-separated bytes per line, trailing newline.
pub fn to_hex(bytes: &[u8]) -> String {
    let mut s = String::new();
    for line in bytes.chunks(16) {
        let l: Vec<String> = line.iter().map(|b| format!("{b:02x}")).collect();
        s.push_str(&l.join(" "));
        s.push('\n');
    }
    s
}

/// Parses hex digits, ignoring all whitespace.
pub fn from_hex(s: &str) -> Vec<u8> {
    let digits: Vec<u8> = s.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
    assert!(digits.len().is_multiple_of(2), "odd number of hex digits");
    digits
        .chunks(2)
        .map(|p| u8::from_str_radix(std::str::from_utf8(p).unwrap(), 16).expect("hex digit"))
        .collect()
}

// ---------------------------------------------------------------------------------
// serde mirrors of the wire layout. Enum variants are listed in the order of their
// documented codes, and each mirror is built from the protocol value by an explicit
// match, so a reordered protocol enum shows up as a byte difference.
// ---------------------------------------------------------------------------------

/// Mirror of the 40-byte header.
#[derive(Serialize)]
pub struct MHeader {
    magic: [u8; 4],
    version: u16,
    kind: u8,
    sender: u8,
    session_id: u64,
    tick: u64,
    seq: u64,
    config_hash: u64,
}

/// Mirror of `SoftwareVersion`.
#[derive(Serialize)]
pub struct MVersion {
    major: u16,
    minor: u16,
    patch: u16,
}

/// Mirror of `Join`.
#[derive(Serialize)]
pub struct MJoin {
    requested_slot: u8,
    token: Vec<u8>,
    client_version: MVersion,
    device: [f64; 4],
}

/// Mirror of `ProfileKind` (u32 variant index).
#[derive(Serialize)]
pub enum MProfileKind {
    Step,
    Ramp,
    Sine,
    Csv,
}

/// Mirror of `HumanForceProfile`.
#[derive(Serialize)]
pub struct MProfile {
    kind: MProfileKind,
    amplitude_n: f64,
    start_tick: u64,
    slope_n_per_s: f64,
    freq_hz: f64,
    phase_rad: f64,
    csv_hash: u64,
    csv_samples: u64,
}

/// Mirror of `SessionConfig`.
#[derive(Serialize)]
pub struct MConfig {
    plant: String,
    period_s: f64,
    delay_ticks: u32,
    ke: f64,
    be: f64,
    k: f64,
    b: f64,
    ks: f64,
    axes: u8,
    timing: u8,
    duration_ticks: u64,
    profiles: [MProfile; 2],
    jitter: MJitter,
    scheme: MScheme,
}

/// Mirror of `SchemeSpec`.
#[derive(Serialize)]
pub struct MScheme {
    kind: u8,
    param: f64,
}

/// Mirror of `SchemeData`.
#[derive(Serialize)]
pub struct MSchemeData {
    wave_u: [f64; 3],
    wave_v: [f64; 3],
    wave_u_int: [f64; 3],
    wave_v_int: [f64; 3],
    e_in_j: f64,
}

fn m_scheme_data(d: &SchemeData) -> MSchemeData {
    MSchemeData {
        wave_u: d.wave_u,
        wave_v: d.wave_v,
        wave_u_int: d.wave_u_int,
        wave_v_int: d.wave_v_int,
        e_in_j: d.e_in_j,
    }
}

/// Mirror of `JitterSpec`.
#[derive(Serialize)]
pub struct MJitter {
    kind: u8,
    sigma_ticks: f64,
    max_ticks: u32,
    seed: u64,
    playout_ticks: u32,
}

/// Mirror of `Welcome`.
#[derive(Serialize)]
pub struct MWelcome {
    slot: u8,
    config: MConfig,
}

/// Mirror of `Start`.
#[derive(Serialize)]
pub struct MStart {
    start_tick: u64,
    timing: u8,
    start_unix_us: u64,
}

/// Mirror of `LeaveReason`.
#[derive(Serialize)]
pub enum MLeaveReason {
    Done,
    Quit,
    Timeout,
    Shutdown,
    SafetyStop,
    Error,
}

/// Mirror of `Leave`.
#[derive(Serialize)]
pub struct MLeave {
    reason: MLeaveReason,
    text: String,
}

/// Mirror of `RejectReason`.
#[derive(Serialize)]
pub enum MRejectReason {
    ConfigMismatch,
    SlotTaken,
    SessionFull,
    BadVersion,
    Unauthorized,
    UnknownSession,
    Malformed,
    DeviceLimit,
}

/// Mirror of `Reject`.
#[derive(Serialize)]
pub struct MReject {
    reason: MRejectReason,
    text: String,
}

/// Mirror of `Uplink`.
#[derive(Serialize)]
pub struct MUplink {
    x: [f64; 3],
    y: [f64; 3],
    scheme: MSchemeData,
    flags: u32,
}

/// Mirror of `Downlink`.
#[derive(Serialize)]
pub struct MDownlink {
    c: [f64; 3],
    xj: [f64; 3],
    xj_tick: u64,
    schemej: MSchemeData,
    flags: u32,
}

/// Mirror of `Retry`.
#[derive(Serialize)]
pub struct MRetry {
    cookie: [u8; 12],
}

/// Mirror of a whole packet: header, then the body (`()` for Heartbeat).
#[derive(Serialize)]
pub struct MPacket<B> {
    header: MHeader,
    body: B,
}

/// The documented kind codes, independent of `MessageKind::code`.
pub fn kind_code(kind: MessageKind) -> u8 {
    match kind {
        MessageKind::Join => 1,
        MessageKind::Welcome => 2,
        MessageKind::Start => 3,
        MessageKind::Leave => 4,
        MessageKind::Heartbeat => 5,
        MessageKind::Reject => 6,
        MessageKind::Retry => 7,
        MessageKind::Uplink => 0x10,
        MessageKind::Downlink => 0x11,
    }
}

fn m_header(p: &Packet) -> MHeader {
    MHeader {
        magic: *b"HNET",
        version: PROTOCOL_VERSION,
        kind: kind_code(p.kind()),
        sender: match p.header.sender {
            Sender::Server => 0,
            Sender::User1 => 1,
            Sender::User2 => 2,
        },
        session_id: p.header.session_id,
        tick: p.header.tick,
        seq: p.header.seq,
        config_hash: p.header.config_hash,
    }
}

fn timing_code(t: TimingMode) -> u8 {
    match t {
        TimingMode::Lockstep => 0,
        TimingMode::Realtime => 1,
    }
}

fn m_profile(p: &HumanForceProfile) -> MProfile {
    MProfile {
        kind: match p.kind {
            ProfileKind::Step => MProfileKind::Step,
            ProfileKind::Ramp => MProfileKind::Ramp,
            ProfileKind::Sine => MProfileKind::Sine,
            ProfileKind::Csv => MProfileKind::Csv,
        },
        amplitude_n: p.amplitude_n,
        start_tick: p.start_tick,
        slope_n_per_s: p.slope_n_per_s,
        freq_hz: p.freq_hz,
        phase_rad: p.phase_rad,
        csv_hash: p.csv_hash,
        csv_samples: p.csv_samples,
    }
}

/// Mirror of a config.
pub fn m_config(c: &SessionConfig) -> MConfig {
    MConfig {
        plant: c.plant.clone(),
        period_s: c.period_s,
        delay_ticks: c.delay_ticks,
        ke: c.ke,
        be: c.be,
        k: c.k,
        b: c.b,
        ks: c.ks,
        axes: c.axes.0,
        timing: timing_code(c.timing),
        duration_ticks: c.duration_ticks,
        profiles: [m_profile(&c.profiles[0]), m_profile(&c.profiles[1])],
        jitter: MJitter {
            kind: c.jitter.kind,
            sigma_ticks: c.jitter.sigma_ticks,
            max_ticks: c.jitter.max_ticks,
            seed: c.jitter.seed,
            playout_ticks: c.jitter.playout_ticks,
        },
        scheme: MScheme {
            kind: c.scheme.kind,
            param: c.scheme.param,
        },
    }
}

/// bincode 1.3.3's bytes for `p`, via `serialize` (legacy) — and, asserted equal,
/// via `DefaultOptions::new().with_fixint_encoding().with_little_endian()`.
pub fn bincode_bytes(p: &Packet) -> Vec<u8> {
    fn both<T: Serialize>(v: &T) -> Vec<u8> {
        use bincode::Options;
        let legacy = bincode::serialize(v).unwrap();
        let opts = bincode::DefaultOptions::new()
            .with_fixint_encoding()
            .with_little_endian()
            .serialize(v)
            .unwrap();
        assert_eq!(
            legacy, opts,
            "bincode legacy vs fixint/little-endian options"
        );
        legacy
    }
    let header = m_header(p);
    match &p.message {
        Message::Join(j) => both(&MPacket {
            header,
            body: MJoin {
                requested_slot: match j.requested_slot {
                    SlotRequest::Any => 0,
                    SlotRequest::One => 1,
                    SlotRequest::Two => 2,
                },
                token: j.token.clone(),
                client_version: MVersion {
                    major: j.client_version.major,
                    minor: j.client_version.minor,
                    patch: j.client_version.patch,
                },
                device: [
                    j.device.max_force_n,
                    j.device.max_stiffness_n_per_m,
                    j.device.max_damping_n_s_per_m,
                    j.device.nominal_rate_hz,
                ],
            },
        }),
        Message::Welcome(w) => both(&MPacket {
            header,
            body: MWelcome {
                slot: match w.slot {
                    Slot::One => 1,
                    Slot::Two => 2,
                },
                config: m_config(&w.config),
            },
        }),
        Message::Start(s) => both(&MPacket {
            header,
            body: MStart {
                start_tick: s.start_tick,
                timing: timing_code(s.timing),
                start_unix_us: s.start_unix_us,
            },
        }),
        Message::Leave(l) => both(&MPacket {
            header,
            body: MLeave {
                reason: match l.reason {
                    LeaveReason::Done => MLeaveReason::Done,
                    LeaveReason::Quit => MLeaveReason::Quit,
                    LeaveReason::Timeout => MLeaveReason::Timeout,
                    LeaveReason::Shutdown => MLeaveReason::Shutdown,
                    LeaveReason::SafetyStop => MLeaveReason::SafetyStop,
                    LeaveReason::Error => MLeaveReason::Error,
                },
                text: l.text.clone(),
            },
        }),
        Message::Heartbeat => both(&MPacket { header, body: () }),
        Message::Reject(r) => both(&MPacket {
            header,
            body: MReject {
                reason: match r.reason {
                    RejectReason::ConfigMismatch => MRejectReason::ConfigMismatch,
                    RejectReason::SlotTaken => MRejectReason::SlotTaken,
                    RejectReason::SessionFull => MRejectReason::SessionFull,
                    RejectReason::BadVersion => MRejectReason::BadVersion,
                    RejectReason::Unauthorized => MRejectReason::Unauthorized,
                    RejectReason::UnknownSession => MRejectReason::UnknownSession,
                    RejectReason::Malformed => MRejectReason::Malformed,
                    RejectReason::DeviceLimit => MRejectReason::DeviceLimit,
                },
                text: r.text.clone(),
            },
        }),
        Message::Retry(r) => both(&MPacket {
            header,
            body: MRetry { cookie: r.cookie },
        }),
        Message::Uplink(u) => both(&MPacket {
            header,
            body: MUplink {
                x: u.x,
                y: u.y,
                scheme: m_scheme_data(&u.scheme),
                flags: u.flags,
            },
        }),
        Message::Downlink(d) => both(&MPacket {
            header,
            body: MDownlink {
                c: d.c,
                xj: d.xj,
                xj_tick: d.xj_tick,
                schemej: m_scheme_data(&d.schemej),
                flags: d.flags,
            },
        }),
    }
}

// ---------------------------------------------------------------------------------
// proptest strategies: valid packets of every kind.
// ---------------------------------------------------------------------------------

/// Any finite f64, including ±0 and subnormals.
pub fn finite() -> impl Strategy<Value = f64> {
    use proptest::num::f64::*;
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

fn vec3() -> impl Strategy<Value = [f64; 3]> {
    [finite(), finite(), finite()]
}

fn text() -> impl Strategy<Value = String> {
    // Up to 100 chars of any Unicode, then cut to the byte cap on a char boundary.
    proptest::collection::vec(any::<char>(), 0..100).prop_map(|cs| {
        let mut s = String::new();
        for c in cs {
            if s.len() + c.len_utf8() > MAX_FIELD_BYTES {
                break;
            }
            s.push(c);
        }
        s
    })
}

fn sender() -> impl Strategy<Value = Sender> {
    prop_oneof![
        Just(Sender::Server),
        Just(Sender::User1),
        Just(Sender::User2)
    ]
}

fn header() -> impl Strategy<Value = Header> {
    (
        sender(),
        any::<u64>(),
        any::<u64>(),
        any::<u64>(),
        any::<u64>(),
    )
        .prop_map(|(sender, session_id, tick, seq, config_hash)| Header {
            sender,
            session_id,
            tick,
            seq,
            config_hash,
        })
}

fn timing() -> impl Strategy<Value = TimingMode> {
    prop_oneof![Just(TimingMode::Lockstep), Just(TimingMode::Realtime)]
}

fn profile() -> impl Strategy<Value = HumanForceProfile> {
    (
        prop_oneof![
            Just(ProfileKind::Step),
            Just(ProfileKind::Ramp),
            Just(ProfileKind::Sine),
            Just(ProfileKind::Csv)
        ],
        (finite(), any::<u64>(), finite(), finite(), finite()),
        (any::<u64>(), any::<u64>()),
    )
        .prop_map(
            |(kind, (amplitude_n, start_tick, slope_n_per_s, freq_hz, phase_rad), (h, n))| {
                HumanForceProfile {
                    kind,
                    amplitude_n,
                    start_tick,
                    slope_n_per_s,
                    freq_hz,
                    phase_rad,
                    csv_hash: h,
                    csv_samples: n,
                }
            },
        )
}

/// Any valid config.
pub fn config() -> impl Strategy<Value = SessionConfig> {
    (
        text(),
        (finite(), any::<u32>()),
        (finite(), finite(), finite(), finite(), finite()),
        (0u8..8, timing(), any::<u64>()),
        (profile(), profile()),
        (0u8..3, finite(), any::<u32>(), any::<u64>(), any::<u32>()),
    )
        .prop_map(
            |(
                plant,
                (period_s, delay_ticks),
                (ke, be, k, b, ks),
                (axes, timing, d),
                (p1, p2),
                (kind, sigma_ticks, max_ticks, seed, playout_ticks),
            )| {
                SessionConfig {
                    scheme: Default::default(),
                    plant,
                    period_s,
                    delay_ticks,
                    ke,
                    be,
                    k,
                    b,
                    ks,
                    axes: Axes(axes),
                    timing,
                    duration_ticks: d,
                    profiles: [p1, p2],
                    jitter: JitterSpec {
                        kind,
                        sigma_ticks,
                        max_ticks,
                        seed,
                        playout_ticks,
                    },
                }
            },
        )
}

fn leave_reason() -> impl Strategy<Value = LeaveReason> {
    prop_oneof![
        Just(LeaveReason::Done),
        Just(LeaveReason::Quit),
        Just(LeaveReason::Timeout),
        Just(LeaveReason::Shutdown),
        Just(LeaveReason::SafetyStop),
        Just(LeaveReason::Error),
    ]
}

fn reject_reason() -> impl Strategy<Value = RejectReason> {
    prop_oneof![
        Just(RejectReason::ConfigMismatch),
        Just(RejectReason::SlotTaken),
        Just(RejectReason::SessionFull),
        Just(RejectReason::BadVersion),
        Just(RejectReason::Unauthorized),
        Just(RejectReason::UnknownSession),
        Just(RejectReason::Malformed),
        Just(RejectReason::DeviceLimit),
    ]
}

/// Any valid packet of `kind`.
pub fn packet_of(kind: MessageKind) -> BoxedStrategy<Packet> {
    match kind {
        MessageKind::Join => (
            header(),
            prop_oneof![
                Just(SlotRequest::Any),
                Just(SlotRequest::One),
                Just(SlotRequest::Two)
            ],
            proptest::collection::vec(any::<u8>(), 0..=MAX_FIELD_BYTES),
            (any::<u16>(), any::<u16>(), any::<u16>()),
            (0.0..1e3f64, 0.0..1e9f64, 0.0..1e6f64, 1.0..1e5f64),
        )
            .prop_map(|(h, requested_slot, token, (a, b, c), (f, k, d, r))| {
                Packet::new(
                    h,
                    Message::Join(Join {
                        requested_slot,
                        token,
                        client_version: SoftwareVersion::new(a, b, c),
                        device: DeviceCaps {
                            max_force_n: f,
                            max_stiffness_n_per_m: k,
                            max_damping_n_s_per_m: d,
                            nominal_rate_hz: r,
                        },
                    }),
                )
            })
            .boxed(),
        MessageKind::Welcome => (
            header(),
            prop_oneof![Just(Slot::One), Just(Slot::Two)],
            config(),
        )
            .prop_map(|(mut h, slot, config)| {
                h.config_hash = config_hash(&config);
                Packet::new(h, Message::Welcome(Welcome { slot, config }))
            })
            .boxed(),
        MessageKind::Start => (header(), any::<u64>(), timing(), any::<u64>())
            .prop_map(|(h, start_tick, timing, start_unix_us)| {
                Packet::new(
                    h,
                    Message::Start(Start {
                        start_tick,
                        timing,
                        start_unix_us,
                    }),
                )
            })
            .boxed(),
        MessageKind::Leave => (header(), leave_reason(), text())
            .prop_map(|(h, reason, text)| Packet::new(h, Message::Leave(Leave { reason, text })))
            .boxed(),
        MessageKind::Heartbeat => header()
            .prop_map(|h| Packet::new(h, Message::Heartbeat))
            .boxed(),
        MessageKind::Reject => (header(), reject_reason(), text())
            .prop_map(|(h, reason, text)| Packet::new(h, Message::Reject(Reject { reason, text })))
            .boxed(),
        MessageKind::Retry => (header(), any::<[u8; 12]>())
            .prop_map(|(h, cookie)| Packet::new(h, Message::Retry(Retry { cookie })))
            .boxed(),
        MessageKind::Uplink => (header(), vec3(), vec3(), scheme_data(), any::<u32>())
            .prop_map(|(h, x, y, scheme, flags)| {
                Packet::new(
                    h,
                    Message::Uplink(Uplink {
                        x,
                        y,
                        scheme,
                        flags,
                    }),
                )
            })
            .boxed(),
        MessageKind::Downlink => (
            header(),
            vec3(),
            vec3(),
            any::<u64>(),
            scheme_data(),
            any::<u32>(),
        )
            .prop_map(|(h, c, xj, xj_tick, schemej, flags)| {
                Packet::new(
                    h,
                    Message::Downlink(Downlink {
                        schemej,
                        c,
                        xj,
                        xj_tick,
                        flags,
                    }),
                )
            })
            .boxed(),
    }
}

/// Any finite scheme data.
fn scheme_data() -> impl Strategy<Value = SchemeData> {
    (vec3(), vec3(), vec3(), vec3(), finite()).prop_map(
        |(wave_u, wave_v, wave_u_int, wave_v_int, e_in_j)| SchemeData {
            wave_u,
            wave_v,
            wave_u_int,
            wave_v_int,
            e_in_j,
        },
    )
}

/// Any valid packet of any kind.
pub fn any_packet() -> impl Strategy<Value = Packet> {
    proptest::sample::select(MessageKind::ALL.to_vec()).prop_flat_map(packet_of)
}
