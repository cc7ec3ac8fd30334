//! Issue #6 test 3: a lockstep session with a session secret runs while ~100 000
//! hostile datagrams hit the server: random bytes, truncated and oversized packets,
//! valid-looking packets with a wrong tag, replays of captured packets (from the
//! bound address and from another one), NaN/Inf values, forged Leaves, and Joins
//! made with a wrong secret. User 1 talks to the server through a relay in this test,
//! which captures its traffic and sends the replays and tampered copies from user
//! 1's own (bound) address.
//!
//! Expected: the recording replays bit-exactly (`check` says "replay: holds"), the
//! server stays up, its resident memory stays below a generous bound, and the server
//! counts the rejections by reason. No timing assertions. The RNG seed is printed
//! (set `HNET_FLOOD_SEED` to repeat a run).
mod common;
use common::{bin, check_with_server_recording, spawn_server, stop_server, Proc};

use protocol::auth::{seal, Secret, TAG_LEN};
use protocol::{
    encode_into, Header, Join, Leave, LeaveReason, Message, Packet, Sender, SlotRequest,
    SoftwareVersion, Uplink,
};
use std::io::Read;
use std::net::{SocketAddr, UdpSocket};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

const SECRET: &str = "flood-test-secret";
const HOSTILE: usize = 100_000;

/// xorshift64*: a tiny deterministic RNG (no dependency).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
    fn bytes(&mut self, len: usize) -> Vec<u8> {
        (0..len).map(|_| self.next() as u8).collect()
    }
}

fn vm_rss_kib(pid: u32) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap()
}

/// Relay between user 1 and the server; keeps the last packets user 1 sent.
struct Relay {
    sock: UdpSocket,
    captured: Mutex<Vec<Vec<u8>>>,
    captured_down: Mutex<Vec<Vec<u8>>>,
    client: Mutex<Option<SocketAddr>>,
    stop: AtomicBool,
}

fn relay(server: SocketAddr) -> Arc<Relay> {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let r = Arc::new(Relay {
        sock,
        captured: Mutex::new(Vec::new()),
        captured_down: Mutex::new(Vec::new()),
        client: Mutex::new(None),
        stop: AtomicBool::new(false),
    });
    let rr = r.clone();
    std::thread::spawn(move || {
        let mut buf = [0u8; 2048];
        while !rr.stop.load(Ordering::Relaxed) {
            let Ok((n, from)) = rr.sock.recv_from(&mut buf) else {
                continue;
            };
            let keep = |v: &Mutex<Vec<Vec<u8>>>| {
                let mut v = v.lock().unwrap();
                if v.len() >= 256 {
                    v.remove(0);
                }
                v.push(buf[..n].to_vec());
            };
            if from == server {
                keep(&rr.captured_down);
                if let Some(c) = *rr.client.lock().unwrap() {
                    let _ = rr.sock.send_to(&buf[..n], c);
                }
            } else {
                *rr.client.lock().unwrap() = Some(from);
                keep(&rr.captured);
                let _ = rr.sock.send_to(&buf[..n], server);
            }
        }
    });
    r
}

fn packet_bytes(p: &Packet, key: Option<&protocol::auth::MacKey>) -> Vec<u8> {
    let mut buf = vec![0u8; protocol::MAX_PACKET_LEN + 2 * TAG_LEN];
    let n = encode_into(p, &mut buf).unwrap();
    let n = match key {
        Some(k) => seal(k, &mut buf, n).unwrap(),
        None => n,
    };
    buf.truncate(n);
    buf
}

fn header(sender: Sender, seq: u64) -> Header {
    Header {
        sender,
        session_id: 1,
        tick: seq,
        seq,
        config_hash: 0,
    }
}

#[test]
fn hostile_flood_does_not_disturb_a_lockstep_session() {
    let seed = std::env::var("HNET_FLOOD_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .as_nanos() as u64
                | 1
        });
    println!("flood seed {seed} (HNET_FLOOD_SEED={seed} repeats it)");
    let mut rng = Rng(seed);
    let dir = std::env::temp_dir().join(format!("hapticnet-flood-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let args = ["--secret", SECRET, "--mode", "lockstep", "--duration", "15"];
    let (mut server, server_addr) = spawn_server(&dir.join("server"), &args);
    let spid = server.0.id();
    let relay = relay(server_addr);
    let relay_addr = relay.sock.local_addr().unwrap().to_string();
    let client = |u: &str, to: &str| {
        Proc(
            Command::new(bin())
                .args(["client", "--server", to, "--user", u, "--paced", "--out"])
                .arg(&dir)
                .env("HAPTICNET_SECRET", SECRET)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap(),
        )
    };
    let mut c1 = client("1", &relay_addr);
    let mut c2 = client("2", &server_addr.to_string());
    let u2 = dir.join("user2.csv");
    let limit = std::time::Instant::now() + Duration::from_secs(30);
    while std::fs::read_to_string(&u2).map_or(0, |t| t.lines().count()) < 200 {
        assert!(std::time::Instant::now() < limit, "run never started");
        std::thread::sleep(Duration::from_millis(10));
    }
    let rss_before = vm_rss_kib(spid);

    let attacker = UdpSocket::bind("127.0.0.1:0").unwrap();
    let wrong = Secret::new(b"not the secret".to_vec())
        .unwrap()
        .handshake_key();
    let random_key = protocol::auth::MacKey::new(&[7; 32]);
    let attacker_cookie = common::cookie_for(&attacker, server_addr, 0);
    let mut sent = [0usize; 10];
    // HNET_FLOOD_ONLY=K sends only category K (for narrowing a failure down).
    let only: Option<usize> = std::env::var("HNET_FLOOD_ONLY")
        .ok()
        .and_then(|s| s.parse().ok());
    for k in 0..HOSTILE {
        let captured = relay.captured.lock().unwrap().clone_last(&mut rng);
        let kind = match only {
            Some(o) => o,
            None => rng.below(10) as usize,
        };
        let (bytes, from_bound): (Vec<u8>, bool) = match kind {
            // 0: random bytes, 0..600 long.
            0 => {
                let len = rng.below(600) as usize;
                (rng.bytes(len), false)
            }
            // 1: a captured packet truncated, or with up to 1500 random bytes appended.
            1 => {
                let mut c = captured.clone();
                if rng.below(2) == 0 {
                    c.truncate(rng.below(c.len() as u64) as usize);
                } else {
                    let extra = rng.below(1500) as usize;
                    c.extend(rng.bytes(extra));
                }
                (c, rng.below(2) == 0)
            }
            // 2: a valid-looking uplink with a random tag.
            2 => {
                let up = Uplink {
                    scheme: Default::default(),
                    x: [0.01, 0.0, 0.0],
                    y: [1.0, 0.0, 0.0],
                    flags: 0,
                };
                let p = Packet::new(header(Sender::User1, 1 << 40), Message::Uplink(up));
                (packet_bytes(&p, Some(&random_key)), false)
            }
            // 3: a replay of a captured packet from user 1's own address.
            3 => (captured, true),
            // 4: the same replay from another address.
            4 => (captured, false),
            // 5: a captured packet with a new seq and a flipped byte, from the bound
            //    address (passes the window, fails the tag).
            5 => {
                let mut c = captured.clone();
                if c.len() >= 40 {
                    let seq = (1u64 << 50) + k as u64;
                    c[24..32].copy_from_slice(&seq.to_le_bytes());
                    let i = 40 + rng.below((c.len() - 40) as u64) as usize;
                    if i < c.len() {
                        c[i] ^= 0x01;
                    }
                }
                (c, true)
            }
            // 6: NaN / Inf in an uplink (encoded by hand: the encoder refuses them).
            6 => {
                let up = Uplink::default();
                let p = Packet::new(header(Sender::User2, 3), Message::Uplink(up));
                let mut b = packet_bytes(&p, Some(&random_key));
                let v = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][rng.below(3) as usize];
                let at = 40 + 8 * rng.below(6) as usize;
                b[at..at + 8].copy_from_slice(&v.to_le_bytes());
                (b, false)
            }
            // 7: a Join made with a wrong secret, with the attacker's own address
            //    cookie (so it reaches the tag check) or without one (a Retry).
            7 => {
                let mut token = rng.bytes(16);
                if rng.below(2) == 0 {
                    token.extend_from_slice(&attacker_cookie);
                }
                let j = Join {
                    requested_slot: SlotRequest::Any,
                    token,
                    client_version: SoftwareVersion::CURRENT,
                    device: protocol::DeviceCaps::phantom(),
                };
                let p = Packet::new(header(Sender::User1, 0), Message::Join(j));
                (packet_bytes(&p, Some(&wrong)), false)
            }
            // 8: a forged Leave for user 2 (would end the session if accepted).
            8 => {
                let l = Leave {
                    reason: LeaveReason::Quit,
                    text: "forged".into(),
                };
                let p = Packet::new(header(Sender::User2, 1 << 41), Message::Leave(l));
                (packet_bytes(&p, Some(&random_key)), rng.below(2) == 0)
            }
            // 9: a replay of a captured downlink, to user 1 (its window drops it).
            _ => {
                let down = relay.captured_down.lock().unwrap().clone_last(&mut rng);
                if let Some(c) = *relay.client.lock().unwrap() {
                    let _ = relay.sock.send_to(&down, c);
                }
                sent[kind] += 1;
                continue;
            }
        };
        let sock = if from_bound { &relay.sock } else { &attacker };
        let _ = sock.send_to(&bytes, server_addr);
        sent[kind] += 1;
        // Bursts of 16 per millisecond: a hard flood, but one the server's receive
        // buffer absorbs while it is descheduled on a busy machine (lockstep has no
        // retransmission: a legitimate datagram dropped by the kernel would stall it).
        if k % 16 == 15 {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    let rss_after = vm_rss_kib(spid);
    println!(
        "sent by category {sent:?}; server VmRSS {rss_before} KiB before, {rss_after} KiB after"
    );

    let mut failed = Vec::new();
    for (name, c) in [("client 1", &mut c1), ("client 2", &mut c2)] {
        let st = c.0.wait().unwrap();
        let mut out = String::new();
        c.0.stderr
            .as_mut()
            .unwrap()
            .read_to_string(&mut out)
            .unwrap();
        if !st.success() {
            failed.push(format!("{name} failed: {out}"));
        }
    }
    assert!(
        server.0.try_wait().unwrap().is_none(),
        "server died (seed {seed})"
    );
    // Memory bounded: a generous bound, not a measurement of speed.
    assert!(
        rss_after < rss_before + 64 * 1024 && rss_after < 512 * 1024,
        "server VmRSS grew from {rss_before} KiB to {rss_after} KiB (seed {seed})"
    );
    relay.stop.store(true, Ordering::Relaxed);
    let stats = stop_server(&mut server);
    let stats_line = stats
        .lines()
        .find(|l| l.starts_with("server: "))
        .unwrap_or_else(|| panic!("no stats line (seed {seed}): {stats}"));
    println!("{stats_line}");
    assert!(failed.is_empty(), "seed {seed}: {failed:?}");
    for reason in [
        "auth: bad join",
        "join: retry sent (address not verified)",
        "auth: replayed",
        "auth: wrong source address",
        "auth: bad tag",
        "decode: non-finite value",
        "decode: bad magic",
    ] {
        assert!(
            stats_line.contains(&format!("\"{reason}\"")),
            "no {reason:?} count (seed {seed}): {stats_line}"
        );
    }
    assert!(stats_line.contains("0 rebinds"), "{stats_line}");
    let text = check_with_server_recording(&dir, &dir.join("server"));
    assert!(text.contains("replay: holds"), "seed {seed}: {text}");
    let rows = std::fs::read_to_string(&u2).unwrap().lines().count() - 1;
    assert_eq!(rows, 15000, "user 2 ran every tick (seed {seed})");
}

/// A random one of the last captured packets (a Heartbeat-sized dummy before any).
trait CloneLast {
    fn clone_last(&self, rng: &mut Rng) -> Vec<u8>;
}

impl CloneLast for Vec<Vec<u8>> {
    fn clone_last(&self, rng: &mut Rng) -> Vec<u8> {
        if self.is_empty() {
            return vec![0u8; 56];
        }
        self[rng.below(self.len() as u64) as usize].clone()
    }
}
