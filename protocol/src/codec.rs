//! Encoding and decoding of whole packets.
//!
//! A packet is the 40-byte header followed by the body of its kind, each laid out in the
//! bincode legacy format by wincode. The header's magic and version are checked by hand
//! first, so a packet of another protocol version is refused as such whatever its
//! length; everything else is read through wincode with a [`MAX_FIELD_BYTES`] cap on
//! every length prefix, then checked field by field (finite floats, axes mask, Welcome
//! config hash).

use wincode::config::Configuration;
use wincode::{SchemaRead, SchemaWrite};

use crate::error::{from_read, from_write, DecodeError, EncodeError, Invalid};
use crate::message::{Header, Message, MessageKind, Packet, Sender, SessionConfig};
use crate::{
    config_hash, CONFIG_FIXED_LEN, DOWNLINK_LEN, HEADER_LEN, MAGIC, MAX_FIELD_BYTES,
    PROTOCOL_VERSION, RETRY_LEN, START_LEN, UPLINK_LEN,
};

/// The wire configuration: bincode legacy (fixed-width little-endian integers, `u64`
/// length prefixes, `u32` enum indices) with every length prefix capped at
/// [`MAX_FIELD_BYTES`].
pub(crate) type WireConfig = Configuration<true, MAX_FIELD_BYTES>;

/// See [`WireConfig`].
pub(crate) const WIRE: WireConfig = Configuration::default()
    .with_fixint_encoding()
    .with_little_endian()
    .with_preallocation_size_limit::<MAX_FIELD_BYTES>();

/// The header exactly as it is on the wire.
#[derive(SchemaWrite, SchemaRead)]
struct WireHeader {
    magic: [u8; 4],
    version: u16,
    kind: u8,
    sender: u8,
    session_id: u64,
    tick: u64,
    seq: u64,
    config_hash: u64,
}

/// Encoded length of a config: the fixed part plus the plant name's bytes.
pub(crate) const fn config_len(config: &SessionConfig) -> usize {
    CONFIG_FIXED_LEN + config.plant.len()
}

/// Exact encoded length of `packet`.
pub(crate) fn encoded_len(packet: &Packet) -> usize {
    let body = match &packet.message {
        // slot u8 + token (u64 len + bytes) + version 3×u16 + device caps 4×f64
        Message::Join(j) => 1 + 8 + j.token.len() + 6 + 32,
        Message::Welcome(w) => 1 + config_len(&w.config),
        Message::Start(_) => START_LEN - HEADER_LEN,
        // reason u32 + text (u64 len + bytes)
        Message::Leave(l) => 4 + 8 + l.text.len(),
        Message::Heartbeat => 0,
        Message::Reject(r) => 4 + 8 + r.text.len(),
        Message::Retry(_) => RETRY_LEN - HEADER_LEN,
        Message::Uplink(_) => UPLINK_LEN - HEADER_LEN,
        Message::Downlink(_) => DOWNLINK_LEN - HEADER_LEN,
    };
    HEADER_LEN + body
}

fn finite(v: f64, field: &'static str) -> Result<(), Invalid> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Invalid::NonFinite(field))
    }
}

fn finite3(v: &[f64; 3], field: &'static str) -> Result<(), Invalid> {
    v.iter().try_for_each(|&x| finite(x, field))
}

fn capped(len: usize, field: &'static str) -> Result<(), Invalid> {
    if len <= MAX_FIELD_BYTES {
        Ok(())
    } else {
        Err(Invalid::Oversize {
            field,
            len,
            max: MAX_FIELD_BYTES,
        })
    }
}

/// Field checks of a config: plant name length, finite floats, axes mask.
pub(crate) fn check_config(c: &SessionConfig) -> Result<(), Invalid> {
    capped(c.plant.len(), "config.plant")?;
    finite(c.period_s, "config.period_s")?;
    finite(c.ke, "config.ke")?;
    finite(c.be, "config.be")?;
    finite(c.k, "config.k")?;
    finite(c.b, "config.b")?;
    finite(c.ks, "config.ks")?;
    if !c.axes.is_valid() {
        return Err(Invalid::Axes(c.axes.0));
    }
    for p in &c.profiles {
        finite(p.amplitude_n, "profile.amplitude_n")?;
        finite(p.slope_n_per_s, "profile.slope_n_per_s")?;
        finite(p.freq_hz, "profile.freq_hz")?;
        finite(p.phase_rad, "profile.phase_rad")?;
    }
    finite(c.jitter.sigma_ticks, "config.jitter.sigma_ticks")?;
    if c.jitter.kind > 2 {
        return Err(Invalid::Jitter(c.jitter.kind));
    }
    finite(c.scheme.param, "config.scheme.param")?;
    if c.scheme.kind > 3 {
        return Err(Invalid::Scheme(c.scheme.kind));
    }
    Ok(())
}

/// The scheme data's values are finite.
fn scheme_data(d: &crate::message::SchemeData, field: &'static str) -> Result<(), Invalid> {
    finite3(&d.wave_u, field)?;
    finite3(&d.wave_v, field)?;
    finite3(&d.wave_u_int, field)?;
    finite3(&d.wave_v_int, field)?;
    finite(d.e_in_j, field)
}

/// Every check the encoder and the decoder both apply.
fn check_packet(p: &Packet) -> Result<(), Invalid> {
    match &p.message {
        Message::Join(j) => {
            capped(j.token.len(), "join.token")?;
            let d = &j.device;
            for (v, field) in [
                (d.max_force_n, "join.device.max_force_n"),
                (d.max_stiffness_n_per_m, "join.device.max_stiffness_n_per_m"),
                (d.max_damping_n_s_per_m, "join.device.max_damping_n_s_per_m"),
                (d.nominal_rate_hz, "join.device.nominal_rate_hz"),
            ] {
                finite(v, field)?;
                if v < 0.0 {
                    return Err(Invalid::Negative(field));
                }
            }
            Ok(())
        }
        Message::Welcome(w) => {
            check_config(&w.config)?;
            let body = config_hash(&w.config);
            if body == p.header.config_hash {
                Ok(())
            } else {
                Err(Invalid::ConfigHash {
                    header: p.header.config_hash,
                    body,
                })
            }
        }
        Message::Leave(l) => capped(l.text.len(), "leave.text"),
        Message::Reject(r) => capped(r.text.len(), "reject.text"),
        Message::Uplink(u) => {
            finite3(&u.x, "uplink.x")?;
            finite3(&u.y, "uplink.y")?;
            scheme_data(&u.scheme, "uplink.scheme")
        }
        Message::Downlink(d) => {
            finite3(&d.c, "downlink.c")?;
            finite3(&d.xj, "downlink.xj")?;
            scheme_data(&d.schemej, "downlink.schemej")
        }
        Message::Start(_) | Message::Heartbeat | Message::Retry(_) => Ok(()),
    }
}

fn write<T>(
    w: &mut &mut [u8],
    value: &T,
    needed: usize,
    available: usize,
) -> Result<(), EncodeError>
where
    T: SchemaWrite<WireConfig, Src = T>,
{
    wincode::config::serialize_into(w, value, WIRE).map_err(|e| from_write(e, needed, available))
}

/// Encodes `packet` into the front of `buf` and returns the number of bytes written
/// ([`Packet::encoded_len`]). Does not allocate; `buf` may be longer than the packet.
/// The packet is checked first (finite floats, field caps, axes mask, a Welcome's
/// header hash), so nothing is written that a peer would refuse.
pub fn encode_into(packet: &Packet, buf: &mut [u8]) -> Result<usize, EncodeError> {
    check_packet(packet)?;
    let needed = encoded_len(packet);
    let available = buf.len();
    let Some(out) = buf.get_mut(..needed) else {
        return Err(EncodeError::BufferTooSmall { needed, available });
    };
    let mut w: &mut [u8] = out;
    let h = &packet.header;
    let header = WireHeader {
        magic: MAGIC,
        version: PROTOCOL_VERSION,
        kind: packet.kind().code(),
        sender: h.sender.code(),
        session_id: h.session_id,
        tick: h.tick,
        seq: h.seq,
        config_hash: h.config_hash,
    };
    write(&mut w, &header, needed, available)?;
    match &packet.message {
        Message::Join(m) => write(&mut w, m, needed, available)?,
        Message::Welcome(m) => write(&mut w, m, needed, available)?,
        Message::Start(m) => write(&mut w, m, needed, available)?,
        Message::Leave(m) => write(&mut w, m, needed, available)?,
        Message::Heartbeat => {}
        Message::Reject(m) => write(&mut w, m, needed, available)?,
        Message::Retry(m) => write(&mut w, m, needed, available)?,
        Message::Uplink(m) => write(&mut w, m, needed, available)?,
        Message::Downlink(m) => write(&mut w, m, needed, available)?,
    }
    if w.is_empty() {
        Ok(needed)
    } else {
        Err(EncodeError::Codec(
            "encoded length differs from encoded_len",
        ))
    }
}

/// Encodes `packet` into `out`, replacing its contents. Reusing one `Vec` keeps the
/// steady state allocation-free (it only grows, up to [`MAX_PACKET_LEN`](crate::MAX_PACKET_LEN)).
pub fn encode_into_vec(packet: &Packet, out: &mut Vec<u8>) -> Result<(), EncodeError> {
    out.clear();
    out.resize(encoded_len(packet), 0);
    match encode_into(packet, out) {
        Ok(n) => {
            out.truncate(n);
            Ok(())
        }
        Err(e) => {
            out.clear();
            Err(e)
        }
    }
}

/// Encodes `packet` into a new `Vec`.
pub fn encode(packet: &Packet) -> Result<Vec<u8>, EncodeError> {
    let mut out = Vec::new();
    encode_into_vec(packet, &mut out)?;
    Ok(out)
}

/// Decodes and checks only the header: magic, version, length of the header, kind and
/// sender codes. Lets a server refuse or route a datagram before decoding its body.
pub fn decode_header(buf: &[u8]) -> Result<(Header, MessageKind), DecodeError> {
    let Some(magic) = buf.first_chunk::<4>() else {
        return Err(DecodeError::Truncated);
    };
    if *magic != MAGIC {
        return Err(DecodeError::BadMagic(*magic));
    }
    let Some(&[v0, v1]) = buf.get(4..6) else {
        return Err(DecodeError::Truncated);
    };
    let version = u16::from_le_bytes([v0, v1]);
    if version != PROTOCOL_VERSION {
        return Err(DecodeError::UnsupportedVersion {
            got: version,
            supported: PROTOCOL_VERSION,
        });
    }
    let Some(bytes) = buf.get(..HEADER_LEN) else {
        return Err(DecodeError::Truncated);
    };
    let h: WireHeader = wincode::config::deserialize_exact(bytes, WIRE).map_err(from_read)?;
    let kind = MessageKind::from_code(h.kind).ok_or(DecodeError::UnknownKind(h.kind))?;
    let sender = Sender::from_code(h.sender).ok_or(DecodeError::InvalidSender(h.sender))?;
    let header = Header {
        sender,
        session_id: h.session_id,
        tick: h.tick,
        seq: h.seq,
        config_hash: h.config_hash,
    };
    Ok((header, kind))
}

fn read<T>(body: &[u8]) -> Result<T, DecodeError>
where
    T: for<'de> SchemaRead<'de, WireConfig, Dst = T>,
{
    wincode::config::deserialize_exact(body, WIRE).map_err(from_read)
}

/// Decodes one datagram. The whole slice must be exactly one packet. Never panics:
/// every malformed input is a [`DecodeError`]. Does not allocate for Start, Heartbeat,
/// Uplink and Downlink.
pub fn decode(buf: &[u8]) -> Result<Packet, DecodeError> {
    let (header, kind) = decode_header(buf)?;
    if let Some(len) = kind.fixed_len() {
        if buf.len() < len {
            return Err(DecodeError::Truncated);
        }
        if buf.len() > len {
            return Err(DecodeError::TrailingBytes);
        }
    }
    let body = buf.get(HEADER_LEN..).ok_or(DecodeError::Truncated)?;
    let message = match kind {
        MessageKind::Join => Message::Join(read(body)?),
        MessageKind::Welcome => Message::Welcome(read(body)?),
        MessageKind::Start => Message::Start(read(body)?),
        MessageKind::Leave => Message::Leave(read(body)?),
        MessageKind::Heartbeat => Message::Heartbeat,
        MessageKind::Reject => Message::Reject(read(body)?),
        MessageKind::Retry => Message::Retry(read(body)?),
        MessageKind::Uplink => Message::Uplink(read(body)?),
        MessageKind::Downlink => Message::Downlink(read(body)?),
    };
    let packet = Packet { header, message };
    check_packet(&packet)?;
    Ok(packet)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::message::*;
    use crate::{HEARTBEAT_LEN, MAX_PACKET_LEN, NO_TICK};

    fn header() -> Header {
        Header {
            sender: Sender::User1,
            session_id: 7,
            tick: 42,
            seq: 3,
            config_hash: 0x1122_3344_5566_7788,
        }
    }

    fn uplink() -> Packet {
        Packet::new(
            header(),
            Message::Uplink(Uplink {
                scheme: Default::default(),
                x: [0.5, 0.0, 0.0],
                y: [-1.25, 0.0, 0.0],
                flags: 0,
            }),
        )
    }

    fn config() -> SessionConfig {
        SessionConfig {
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
            duration_ticks: 1000,
            profiles: [
                HumanForceProfile::step(1.0, 0),
                HumanForceProfile::step(-1.0, 0),
            ],
            jitter: crate::message::JitterSpec::NONE,
        }
    }

    fn welcome() -> Packet {
        let config = config();
        Packet::new(
            Header {
                sender: Sender::Server,
                config_hash: config_hash(&config),
                ..header()
            },
            Message::Welcome(Welcome {
                slot: Slot::One,
                config,
            }),
        )
    }

    #[test]
    fn current_version_is_the_crate_version() {
        let v = SoftwareVersion::CURRENT;
        let s = format!("{}.{}.{}", v.major, v.minor, v.patch);
        assert_eq!(s, env!("CARGO_PKG_VERSION"));
    }

    #[test]
    fn uplink_is_fixed_size_and_round_trips() {
        let p = uplink();
        let mut buf = [0u8; UPLINK_LEN];
        assert_eq!(encode_into(&p, &mut buf), Ok(UPLINK_LEN));
        assert_eq!(decode(&buf), Ok(p));
    }

    #[test]
    fn header_layout() {
        let mut buf = [0u8; UPLINK_LEN];
        encode_into(&uplink(), &mut buf).unwrap();
        assert_eq!(&buf[0..4], b"HNET");
        assert_eq!(&buf[4..6], &PROTOCOL_VERSION.to_le_bytes());
        assert_eq!(buf[6], 0x10);
        assert_eq!(buf[7], 1);
        assert_eq!(&buf[8..16], &7u64.to_le_bytes());
        assert_eq!(&buf[16..24], &42u64.to_le_bytes());
        assert_eq!(&buf[24..32], &3u64.to_le_bytes());
        assert_eq!(&buf[32..40], &0x1122_3344_5566_7788u64.to_le_bytes());
        assert_eq!(&buf[40..48], &0.5f64.to_le_bytes());
    }

    #[test]
    fn encoded_len_matches_for_every_kind() {
        let h = header();
        let msgs = [
            Message::Join(Join {
                requested_slot: SlotRequest::Any,
                token: vec![1, 2, 3],
                client_version: SoftwareVersion::new(0, 1, 0),
                device: DeviceCaps {
                    max_force_n: 8.5,
                    max_stiffness_n_per_m: 141096.0,
                    max_damping_n_s_per_m: 70.5,
                    nominal_rate_hz: 1000.0,
                },
            }),
            Message::Start(Start {
                start_tick: 5,
                start_unix_us: 7,
                timing: TimingMode::Realtime,
            }),
            Message::Leave(Leave {
                reason: LeaveReason::Quit,
                text: "bye".into(),
            }),
            Message::Heartbeat,
            Message::Reject(Reject {
                reason: RejectReason::SlotTaken,
                text: "slot 1 taken".into(),
            }),
            Message::Downlink(Downlink {
                schemej: Default::default(),
                c: [1.0, 2.0, 3.0],
                xj: [0.0; 3],
                xj_tick: NO_TICK,
                flags: 4,
            }),
        ];
        for m in msgs {
            let p = Packet::new(h, m);
            let bytes = encode(&p).unwrap();
            assert_eq!(bytes.len(), p.encoded_len());
            if let Some(n) = p.kind().fixed_len() {
                assert_eq!(n, bytes.len());
            }
            assert_eq!(decode(&bytes), Ok(p));
        }
        let w = welcome();
        let bytes = encode(&w).unwrap();
        assert_eq!(bytes.len(), w.encoded_len());
        assert_eq!(decode(&bytes), Ok(w));
        assert_eq!(HEARTBEAT_LEN, HEADER_LEN);
    }

    #[test]
    fn buffer_too_small() {
        let mut buf = [0u8; UPLINK_LEN - 1];
        assert_eq!(
            encode_into(&uplink(), &mut buf),
            Err(EncodeError::BufferTooSmall {
                needed: UPLINK_LEN,
                available: UPLINK_LEN - 1
            })
        );
    }

    #[test]
    fn vec_is_reused() {
        let mut v = Vec::with_capacity(MAX_PACKET_LEN);
        let cap = v.capacity();
        for _ in 0..3 {
            encode_into_vec(&uplink(), &mut v).unwrap();
            assert_eq!(v.len(), UPLINK_LEN);
        }
        assert_eq!(v.capacity(), cap);
    }

    #[test]
    fn rejects_bad_magic_version_kind_sender() {
        let good = encode(&uplink()).unwrap();
        let mut b = good.clone();
        b[0] = b'X';
        assert_eq!(decode(&b), Err(DecodeError::BadMagic(*b"XNET")));
        let mut b = good.clone();
        b[4] = 9;
        assert_eq!(
            decode(&b),
            Err(DecodeError::UnsupportedVersion {
                got: 9,
                supported: PROTOCOL_VERSION
            })
        );
        // A version mismatch is reported even for a packet too short for our header.
        assert_eq!(
            decode(&b[..6]),
            Err(DecodeError::UnsupportedVersion {
                got: 9,
                supported: PROTOCOL_VERSION
            })
        );
        let mut b = good.clone();
        b[6] = 0x7f;
        assert_eq!(decode(&b), Err(DecodeError::UnknownKind(0x7f)));
        let mut b = good;
        b[7] = 3;
        assert_eq!(decode(&b), Err(DecodeError::InvalidSender(3)));
    }

    /// A version-3 peer (no wave integrals in SchemeData, shorter Uplink and
    /// Downlink) is refused at the header with a version mismatch, like any other
    /// version, before its lengths are looked at; the same bytes at version 4 decode.
    #[test]
    fn a_version_3_packet_is_refused_at_the_header() {
        assert_eq!(PROTOCOL_VERSION, 4);
        let good = encode(&uplink()).unwrap();
        assert!(decode(&good).is_ok());
        let mut b = good.clone();
        b[4..6].copy_from_slice(&3u16.to_le_bytes());
        let want = Err(DecodeError::UnsupportedVersion {
            got: 3,
            supported: 4,
        });
        assert_eq!(decode(&b), want);
        // A version-3 Uplink was 48 bytes shorter (two 3-axis f64 fields fewer).
        assert_eq!(decode(&b[..UPLINK_LEN - 48]), want);
    }

    #[test]
    fn rejects_wrong_length() {
        let good = encode(&uplink()).unwrap();
        for n in 0..good.len() {
            assert!(decode(&good[..n]).is_err(), "prefix {n}");
        }
        assert_eq!(decode(&good[..UPLINK_LEN - 1]), Err(DecodeError::Truncated));
        let mut long = good.clone();
        long.push(0);
        assert_eq!(decode(&long), Err(DecodeError::TrailingBytes));
        let w = encode(&welcome()).unwrap();
        assert_eq!(decode(&w[..w.len() - 1]), Err(DecodeError::Truncated));
        let mut long = w;
        long.push(0);
        assert_eq!(decode(&long), Err(DecodeError::TrailingBytes));
    }

    #[test]
    fn rejects_non_finite() {
        let mut b = encode(&uplink()).unwrap();
        b[48..56].copy_from_slice(&f64::NAN.to_le_bytes());
        assert_eq!(
            decode(&b),
            Err(DecodeError::NonFinite { field: "uplink.x" })
        );
        b[48..56].copy_from_slice(&0.0f64.to_le_bytes());
        b[64..72].copy_from_slice(&f64::NEG_INFINITY.to_le_bytes());
        assert_eq!(
            decode(&b),
            Err(DecodeError::NonFinite { field: "uplink.y" })
        );
        let mut p = uplink();
        if let Message::Uplink(u) = &mut p.message {
            u.y[2] = f64::INFINITY;
        }
        assert_eq!(
            encode(&p),
            Err(EncodeError::NonFinite { field: "uplink.y" })
        );
        // The wave integrals (SchemeData bytes 48..96, the Uplink's 136..184).
        let mut b = encode(&uplink()).unwrap();
        b[160..168].copy_from_slice(&f64::NAN.to_le_bytes());
        assert_eq!(
            decode(&b),
            Err(DecodeError::NonFinite {
                field: "uplink.scheme"
            })
        );
    }

    #[test]
    fn rejects_hostile_lengths_without_allocating() {
        let p = Packet::new(
            header(),
            Message::Leave(Leave {
                reason: LeaveReason::Done,
                text: "ok".into(),
            }),
        );
        let mut b = encode(&p).unwrap();
        // text length prefix sits after the u32 reason
        b[44..52].copy_from_slice(&u64::MAX.to_le_bytes());
        assert_eq!(
            decode(&b),
            Err(DecodeError::Oversize {
                len: u64::MAX,
                max: MAX_FIELD_BYTES
            })
        );
        b[44..52].copy_from_slice(&((MAX_FIELD_BYTES as u64) + 1).to_le_bytes());
        assert!(matches!(decode(&b), Err(DecodeError::Oversize { .. })));
        b[44..52].copy_from_slice(&(MAX_FIELD_BYTES as u64).to_le_bytes());
        assert_eq!(decode(&b), Err(DecodeError::Truncated));
    }

    #[test]
    fn rejects_invalid_enum_and_utf8() {
        let p = Packet::new(
            header(),
            Message::Reject(Reject {
                reason: RejectReason::Unauthorized,
                text: "no".into(),
            }),
        );
        let mut b = encode(&p).unwrap();
        b[40..44].copy_from_slice(&99u32.to_le_bytes());
        assert_eq!(decode(&b), Err(DecodeError::InvalidEnum { tag: 99 }));
        let mut b = encode(&p).unwrap();
        b[52] = 0xff;
        assert_eq!(decode(&b), Err(DecodeError::InvalidUtf8));

        let mut b = encode(&welcome()).unwrap();
        b[40] = 3; // slot 3 does not exist
        assert_eq!(decode(&b), Err(DecodeError::InvalidEnum { tag: 3 }));
    }

    #[test]
    fn oversize_fields_are_refused_on_encode() {
        let p = Packet::new(
            header(),
            Message::Join(Join {
                requested_slot: SlotRequest::Two,
                token: vec![0; MAX_FIELD_BYTES + 1],
                client_version: SoftwareVersion::default(),
                device: DeviceCaps {
                    max_force_n: 8.5,
                    max_stiffness_n_per_m: 141096.0,
                    max_damping_n_s_per_m: 70.5,
                    nominal_rate_hz: 1000.0,
                },
            }),
        );
        assert_eq!(
            encode(&p),
            Err(EncodeError::Oversize {
                field: "join.token",
                len: MAX_FIELD_BYTES + 1,
                max: MAX_FIELD_BYTES
            })
        );
    }

    #[test]
    fn welcome_hash_must_match_its_config() {
        let mut w = welcome();
        w.header.config_hash ^= 1;
        assert!(matches!(
            encode(&w),
            Err(EncodeError::ConfigHashMismatch { .. })
        ));
        let good = welcome();
        let mut b = encode(&good).unwrap();
        b[32] ^= 1;
        assert!(matches!(
            decode(&b),
            Err(DecodeError::ConfigHashMismatch { .. })
        ));
    }

    #[test]
    fn invalid_axes() {
        let mut w = welcome();
        if let Message::Welcome(m) = &mut w.message {
            m.config.axes = Axes(0b1001);
            w.header.config_hash = config_hash(&m.config);
        }
        assert_eq!(encode(&w), Err(EncodeError::InvalidAxes(0b1001)));
        // On the wire: header 40, slot 1, plant 8 + 8, period 8, delay 4, 5 gains × 8.
        let mut b = encode(&welcome()).unwrap();
        let axes_at = HEADER_LEN + 1 + 8 + "thesis-x".len() + 8 + 4 + 5 * 8;
        assert_eq!(b[axes_at], Axes::X.0);
        b[axes_at] = 0b1000_0001;
        assert_eq!(decode(&b), Err(DecodeError::InvalidAxes(0b1000_0001)));
    }
}
