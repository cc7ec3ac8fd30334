//! Codec cost per message kind: `encode_into` and `decode` in ns/packet against a
//! memcpy of the same encoded bytes (the floor for touching that many bytes).
//! The sample packets are those of `protocol/tests/common` (the golden vectors).

use super::{Better, Ctx, Figure};
use anyhow::Result;
use protocol::*;
use std::hint::black_box;
use std::time::Instant;

fn sample_config() -> SessionConfig {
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
        jitter: protocol::JitterSpec::NONE,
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

/// One sample packet per kind, named.
pub fn samples() -> Vec<(&'static str, Packet)> {
    let hash = config_hash(&sample_config());
    vec![
        (
            "uplink",
            Packet::new(
                h(Sender::User1, 1, 1234, 1236, hash),
                Message::Uplink(Uplink {
                    scheme: Default::default(),
                    x: [0.0125, 0.0, 0.0],
                    y: [-0.75, 0.0, 0.0],
                    flags: 0,
                }),
            ),
        ),
        (
            "downlink",
            Packet::new(
                h(Sender::Server, 1, 1234, 1240, hash),
                Message::Downlink(Downlink {
                    schemej: Default::default(),
                    c: [1.5, 0.0, 0.0],
                    xj: [-0.01, 0.0, 0.0],
                    xj_tick: 1233,
                    flags: 0x4,
                }),
            ),
        ),
        (
            "heartbeat",
            Packet::new(h(Sender::User1, 1, 17, 18, hash), Message::Heartbeat),
        ),
        (
            "join",
            Packet::new(
                h(Sender::User1, 0, 0, 0, 0),
                Message::Join(Join {
                    requested_slot: SlotRequest::Any,
                    token: b"secret".to_vec(),
                    client_version: SoftwareVersion::CURRENT,
                    device: protocol::DeviceCaps::phantom(),
                }),
            ),
        ),
        (
            "welcome",
            Packet::new(
                h(Sender::Server, 1, 0, 0, hash),
                Message::Welcome(Welcome {
                    slot: Slot::One,
                    config: sample_config(),
                }),
            ),
        ),
        (
            "start",
            Packet::new(
                h(Sender::Server, 1, 0, 1, hash),
                Message::Start(Start {
                    start_tick: 100,
                    timing: TimingMode::Realtime,
                    start_unix_us: 1_797_164_130_303_438,
                }),
            ),
        ),
        (
            "leave",
            Packet::new(
                h(Sender::User2, 1, 5000, 5001, hash),
                Message::Leave(Leave {
                    reason: LeaveReason::Done,
                    text: "run complete".into(),
                }),
            ),
        ),
        (
            "reject",
            Packet::new(
                h(Sender::Server, 1, 0, 2, hash),
                Message::Reject(Reject {
                    reason: RejectReason::SlotTaken,
                    text: "slot 1 is taken".into(),
                }),
            ),
        ),
    ]
}

/// ns per call of `f`, best of `repeats` batches of `iters`.
fn ns_per(iters: u64, repeats: usize, mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let t0 = Instant::now();
        for _ in 0..iters {
            f();
        }
        best = best.min(t0.elapsed().as_secs_f64() * 1e9 / iters as f64);
    }
    best
}

/// Runs the group.
pub fn run(ctx: &Ctx) -> Result<Vec<Figure>> {
    let iters: u64 = if ctx.quick { 200_000 } else { 2_000_000 };
    let repeats = if ctx.quick { 3 } else { 5 };
    let mut figs = Vec::new();
    let mut buf = vec![0u8; MAX_PACKET_LEN];
    let mut copy = vec![0u8; MAX_PACKET_LEN];
    for (name, pkt) in samples() {
        let bytes = encode(&pkt)?;
        let len = bytes.len();
        anyhow::ensure!(decode(&bytes)? == pkt, "{name}: decode(encode(p)) != p");
        let memcpy = ns_per(iters, repeats, || {
            copy[..len].copy_from_slice(black_box(&bytes[..]));
            black_box(&mut copy);
        });
        let mut enc_err = None;
        let enc = ns_per(iters, repeats, || {
            if let Err(e) = encode_into(black_box(&pkt), &mut buf) {
                enc_err = Some(e);
            }
            black_box(&mut buf);
        });
        if let Some(e) = enc_err {
            return Err(e.into());
        }
        let mut dec_ok = true;
        let dec = ns_per(iters, repeats, || {
            dec_ok &= black_box(decode(black_box(&bytes[..]))).is_ok();
        });
        anyhow::ensure!(dec_ok, "{name}: decode failed");
        figs.push(
            Figure::new(
                &format!("encode_{name}_ns"),
                enc,
                Some(memcpy),
                "ns",
                Better::Lower,
                "memcpy of the same bytes",
            )
            .note(format!("{len} bytes")),
        );
        figs.push(Figure::new(
            &format!("decode_{name}_ns"),
            dec,
            Some(memcpy),
            "ns",
            Better::Lower,
            "memcpy of the same bytes",
        ));
    }
    Ok(figs)
}
