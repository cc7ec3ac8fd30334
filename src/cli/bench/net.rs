//! Network figures on loopback. Baselines, in the same run, with std sockets: an
//! echo thread answering two client sockets (the same two-datagrams-out,
//! two-back pattern as one lockstep tick) and a direct one-way datagram between
//! two sockets. Measured: a real `hapticnet server` process in lockstep mode,
//! driven by two users speaking the wire protocol from this thread: the tick RTT
//! (both uplinks out → both downlinks back), lockstep ticks/s for one session,
//! and, paced at 1 kHz, the user → server → user latency of the completing uplink.
//! Then the same lockstep tick RTT with the server on `--transport quic`, the two
//! users each on its own QUIC connection (datagrams over TLS 1.3), against the raw
//! UDP tick RTT of the same run.

use super::super::child_server::ServerProc;
use super::{Better, Ctx, Figure};
use anyhow::{bail, Context, Result};
use protocol::*;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// Percentile (nearest rank) of sorted `v`.
pub fn pct(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let i = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[i]
}

/// Sorts and returns (p50, p99, max).
pub fn summary(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(|a, b| a.total_cmp(b));
    (pct(v, 0.5), pct(v, 0.99), *v.last().unwrap_or(&f64::NAN))
}

fn us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

/// Absolute 1 kHz deadlines, spin-waited (the same for baseline and measured).
struct Paced {
    next: Instant,
}

impl Paced {
    fn new() -> Paced {
        Paced {
            next: Instant::now() + Duration::from_millis(1),
        }
    }
    fn wait(&mut self) {
        let now = Instant::now();
        if self.next > now + Duration::from_micros(200) {
            std::thread::sleep(self.next - now - Duration::from_micros(200));
        }
        while Instant::now() < self.next {
            std::hint::spin_loop();
        }
        self.next += Duration::from_millis(1);
    }
}

fn client_socket(to: SocketAddr) -> Result<UdpSocket> {
    let s = UdpSocket::bind("127.0.0.1:0")?;
    s.connect(to)?;
    s.set_read_timeout(Some(Duration::from_secs(2)))?;
    Ok(s)
}

/// The echo baseline: (pair RTT samples back-to-back, pair RTT paced, one-way paced).
fn baseline(n_b2b: usize, n_paced: usize) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let echo = UdpSocket::bind("127.0.0.1:0")?;
    let addr = echo.local_addr()?;
    echo.set_read_timeout(Some(Duration::from_millis(200)))?;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop2 = stop.clone();
    let th = std::thread::spawn(move || {
        let mut b = [0u8; 2048];
        while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
            if let Ok((n, from)) = echo.recv_from(&mut b) {
                let _ = echo.send_to(&b[..n], from);
            }
        }
    });
    let a = client_socket(addr)?;
    let b = client_socket(addr)?;
    let up = [7u8; UPLINK_LEN];
    let mut rx = [0u8; 2048];
    let mut pair = |n: usize, paced: bool| -> Result<Vec<f64>> {
        let mut v = Vec::with_capacity(n);
        let mut p = Paced::new();
        for _ in 0..n {
            if paced {
                p.wait();
            }
            let t0 = Instant::now();
            a.send(&up)?;
            b.send(&up)?;
            a.recv(&mut rx)?;
            b.recv(&mut rx)?;
            v.push(us(t0.elapsed()));
        }
        Ok(v)
    };
    let r1 = pair(n_b2b, false);
    let r2 = pair(n_paced, true);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = th.join();
    // Direct one-way: a → c, both in this thread (c is blocked in recv when it lands).
    let c = UdpSocket::bind("127.0.0.1:0")?;
    c.set_read_timeout(Some(Duration::from_secs(2)))?;
    let d = client_socket(c.local_addr()?)?;
    let (tx_t, rx_t) = std::sync::mpsc::channel::<Instant>();
    let recv_th = std::thread::spawn(move || -> Vec<f64> {
        let mut b = [0u8; 2048];
        let mut v = Vec::new();
        while let Ok(t0) = rx_t.recv() {
            if c.recv(&mut b).is_ok() {
                v.push(us(t0.elapsed()));
            }
        }
        v
    });
    let mut p = Paced::new();
    for _ in 0..n_paced {
        p.wait();
        let t0 = Instant::now();
        tx_t.send(t0).ok();
        d.send(&up)?;
    }
    drop(tx_t);
    let ow = recv_th.join().unwrap_or_default();
    Ok((r1?, r2?, ow))
}

/// Spawns `hapticnet server` in `mode` for `ticks` ticks of 1 ms.
fn spawn_server(ticks: u64, mode: &str) -> Result<(ServerProc, SocketAddr)> {
    let (p, a, _) = spawn_server_on(ticks, mode, "udp")?;
    Ok((p, a))
}

/// [`spawn_server`] on `transport`; with quic also the certificate fingerprint.
fn spawn_server_on(
    ticks: u64,
    mode: &str,
    transport: &str,
) -> Result<(ServerProc, SocketAddr, Option<String>)> {
    let args = [
        "--peer-timeout-ms=5000".to_string(),
        format!("--mode={mode}"),
        "--period=0.001".to_string(),
        format!("--duration={}", ticks as f64 / 1000.0),
    ];
    super::super::child_server::spawn(&format!("bench-srv-{mode}-{transport}"), transport, &args)
}

/// One user on its own QUIC connection, speaking the wire protocol.
struct QuicUser {
    link: client::quic::QuicLink,
    /// Header fields and sequence numbers of this user's packets.
    out: Outbox,
    tx: Vec<u8>,
}

impl QuicUser {
    fn send(&mut self, tick: u64, m: Message) -> Result<()> {
        let p = self.out.packet(tick, m);
        let n = encode_into(&p, &mut self.tx)?;
        self.link
            .conn
            .send_datagram(bytes::Bytes::copy_from_slice(&self.tx[..n]))?;
        Ok(())
    }

    async fn recv_kind(&mut self, kind: MessageKind) -> Result<Packet> {
        loop {
            let d = tokio::time::timeout(Duration::from_secs(2), self.link.conn.read_datagram())
                .await
                .context("no answer from server")??;
            let p = decode(&d)?;
            if p.kind() == kind {
                return Ok(p);
            }
            if let Message::Reject(r) = &p.message {
                bail!("server rejected: {:?} {}", r.reason, r.text);
            }
        }
    }

    fn uplink(&mut self, tick: u64) -> Result<()> {
        self.send(
            tick,
            Message::Uplink(Uplink {
                scheme: Default::default(),
                x: [1e-3, 0.0, 0.0],
                y: [0.5, 0.0, 0.0],
                flags: 0,
            }),
        )
    }

    async fn downlink(&mut self, tick: u64) -> Result<()> {
        loop {
            let p = self.recv_kind(MessageKind::Downlink).await?;
            if p.header.tick >= tick {
                return Ok(());
            }
        }
    }
}

/// Lockstep tick RTT samples (µs), back to back, with the server on QUIC: both
/// users' uplinks out, both downlinks back, each user on its own connection.
fn quic_rtt(n: usize) -> Result<Vec<f64>> {
    let (_srv, addr, pin) = spawn_server_on(n as u64 + 10, "lockstep", "quic")?;
    let pin = client::quic::parse_sha256(&pin.context("no fingerprint")?)?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async move {
        let mut users = Vec::new();
        for (sender, slot) in [
            (Sender::User1, SlotRequest::One),
            (Sender::User2, SlotRequest::Two),
        ] {
            let link = client::quic::connect(addr, pin, Duration::from_secs(5)).await?;
            let mut u = QuicUser {
                link,
                out: Outbox {
                    sender,
                    session_id: 42,
                    config_hash: 0,
                    next_seq: 0,
                },
                tx: vec![0; MAX_PACKET_LEN],
            };
            // Join, take the address cookie from the Retry, Join again with it.
            let join = |token: Vec<u8>| {
                Message::Join(Join {
                    requested_slot: slot,
                    token,
                    client_version: SoftwareVersion::CURRENT,
                    device: protocol::DeviceCaps::phantom(),
                })
            };
            u.send(0, join(Vec::new()))?;
            let Message::Retry(r) = u.recv_kind(MessageKind::Retry).await?.message else {
                anyhow::bail!("no Retry from the server");
            };
            u.send(0, join(r.cookie.to_vec()))?;
            let w = u.recv_kind(MessageKind::Welcome).await?;
            u.out.config_hash = w.header.config_hash;
            users.push(u);
        }
        let [mut u1, mut u2]: [QuicUser; 2] =
            users.try_into().map_err(|_| anyhow::anyhow!("two users"))?;
        u1.recv_kind(MessageKind::Start).await?;
        u2.recv_kind(MessageKind::Start).await?;
        let mut v = Vec::with_capacity(n);
        for t in 0..n as u64 {
            let t0 = Instant::now();
            u1.uplink(t)?;
            u2.uplink(t)?;
            u1.downlink(t).await?;
            u2.downlink(t).await?;
            v.push(us(t0.elapsed()));
        }
        for u in [u1, u2] {
            u.link.close(Duration::ZERO).await;
        }
        Ok(v)
    })
}

/// One user of a session, speaking the wire protocol.
pub struct User {
    sock: UdpSocket,
    /// Header fields and sequence numbers of this user's packets.
    out: Outbox,
    tx: Vec<u8>,
    rx: Vec<u8>,
}

impl User {
    fn send(&mut self, tick: u64, m: Message) -> Result<()> {
        let p = self.out.packet(tick, m);
        let n = encode_into(&p, &mut self.tx)?;
        self.sock.send(&self.tx[..n])?;
        Ok(())
    }

    /// Receives until a packet of `kind` arrives; returns it.
    fn recv_kind(&mut self, kind: MessageKind) -> Result<Packet> {
        loop {
            let n = self
                .sock
                .recv(&mut self.rx)
                .context("no answer from server")?;
            let p = decode(&self.rx[..n])?;
            if p.kind() == kind {
                return Ok(p);
            }
            if let Message::Reject(r) = &p.message {
                bail!("server rejected: {:?} {}", r.reason, r.text);
            }
        }
    }

    /// Sends the uplink of `tick`.
    pub fn uplink(&mut self, tick: u64) -> Result<()> {
        self.send(
            tick,
            Message::Uplink(Uplink {
                scheme: Default::default(),
                x: [1e-3, 0.0, 0.0],
                y: [0.5, 0.0, 0.0],
                flags: 0,
            }),
        )
    }

    /// Waits for the downlink of `tick` (skips older ones).
    pub fn downlink(&mut self, tick: u64) -> Result<()> {
        loop {
            let p = self.recv_kind(MessageKind::Downlink)?;
            if p.header.tick >= tick {
                return Ok(());
            }
        }
    }
}

/// Joins both users of session `session` at `server` and waits for Start.
pub fn join_pair(server: SocketAddr, session: u64) -> Result<[User; 2]> {
    let mk = |sender| -> Result<User> {
        Ok(User {
            sock: client_socket(server)?,
            out: Outbox {
                sender,
                session_id: session,
                config_hash: 0,
                next_seq: 0,
            },
            tx: vec![0; MAX_PACKET_LEN],
            rx: vec![0; 2048],
        })
    };
    let mut users = [mk(Sender::User1)?, mk(Sender::User2)?];
    for (u, slot) in users.iter_mut().zip([SlotRequest::One, SlotRequest::Two]) {
        // Join, take the address cookie from the Retry, Join again with it.
        let join = |token: Vec<u8>| {
            Message::Join(Join {
                requested_slot: slot,
                token,
                client_version: SoftwareVersion::CURRENT,
                device: protocol::DeviceCaps::phantom(),
            })
        };
        u.send(0, join(Vec::new()))?;
        let Message::Retry(r) = u.recv_kind(MessageKind::Retry)?.message else {
            anyhow::bail!("no Retry from the server");
        };
        u.send(0, join(r.cookie.to_vec()))?;
        let w = u.recv_kind(MessageKind::Welcome)?;
        u.out.config_hash = w.header.config_hash;
    }
    for u in users.iter_mut() {
        u.recv_kind(MessageKind::Start)?;
    }
    Ok(users)
}

/// Runs the group.
pub fn run(ctx: &Ctx) -> Result<Vec<Figure>> {
    let n_b2b: usize = if ctx.quick { 20_000 } else { 200_000 };
    let n_paced: usize = if ctx.quick { 2_000 } else { 10_000 };
    let (mut base_b2b, mut base_paced, mut base_ow) = baseline(n_b2b, n_paced)?;

    let total = (n_b2b + n_paced + 10) as u64;
    let (_srv, addr) = spawn_server(total, "lockstep")?;
    let [mut u1, mut u2] = join_pair(addr, 42)?;
    let mut rtt = Vec::with_capacity(n_b2b);
    let t_all = Instant::now();
    for n in 0..n_b2b as u64 {
        let t0 = Instant::now();
        u1.uplink(n)?;
        u2.uplink(n)?;
        u1.downlink(n)?;
        u2.downlink(n)?;
        rtt.push(us(t0.elapsed()));
    }
    let b2b_s = t_all.elapsed().as_secs_f64();
    let mut paced_rtt = Vec::with_capacity(n_paced);
    let mut ow = Vec::with_capacity(2 * n_paced);
    let mut p = Paced::new();
    for n in n_b2b as u64..(n_b2b + n_paced) as u64 {
        p.wait();
        let t0 = Instant::now();
        u1.uplink(n)?;
        u2.uplink(n)?;
        let t_sent = Instant::now();
        u1.downlink(n)?;
        ow.push(us(t_sent.elapsed()));
        u2.downlink(n)?;
        ow.push(us(t_sent.elapsed()));
        paced_rtt.push(us(t0.elapsed()));
    }
    let base_rate = n_b2b as f64 / base_b2b.iter().sum::<f64>() * 1e6;
    let rate = n_b2b as f64 / b2b_s;
    let (bp50, bp99, bmax) = summary(&mut base_b2b);
    let (p50, p99, max) = summary(&mut rtt);
    let (bpp50, bpp99, _) = summary(&mut base_paced);
    let (pp50, pp99, _) = summary(&mut paced_rtt);
    let (bo50, bo99, bomax) = summary(&mut base_ow);
    let (o50, o99, omax) = summary(&mut ow);
    drop(_srv);
    let n_quic = n_b2b / 4;
    let mut qrtt = quic_rtt(n_quic)?;
    let (q50, q99, qmax) = summary(&mut qrtt);
    let udp_server = "the same lockstep server on raw UDP, this run";
    let pair = "std UDP echo, 2 sockets, back-to-back";
    let paced = "std UDP echo, 2 sockets, paced 1 kHz";
    let direct = "std UDP direct one-way, paced 1 kHz";
    Ok(vec![
        Figure::new("lockstep_tick_rtt_p50_us", p50, Some(bp50), "us", Better::Lower, pair)
            .target("ratio <= 1.5", Some(p50 / bp50 <= 1.5))
            .note(format!(
                "{n_b2b} ticks; 2 uplinks out, 2 downlinks back per tick; max {max:.0} us (baseline {bmax:.0} us)"
            )),
        Figure::new("lockstep_tick_rtt_p99_us", p99, Some(bp99), "us", Better::Lower, pair),
        Figure::new("lockstep_ticks_per_s", rate, Some(base_rate), "ticks/s", Better::Higher, pair)
            .target(">= 20000 ticks/s", Some(rate >= 20_000.0)),
        Figure::new("paced_tick_rtt_p50_us", pp50, Some(bpp50), "us", Better::Lower, paced),
        Figure::new("paced_tick_rtt_p99_us", pp99, Some(bpp99), "us", Better::Lower, paced)
            .note(format!("{n_paced} ticks at 1 kHz")),
        Figure::new("paced_one_way_p50_us", o50, Some(bo50), "us", Better::Lower, direct).note(
            "completing uplink sent -> downlink received at each user (user -> server -> user, two hops)",
        ),
        Figure::new("paced_one_way_p99_us", o99, Some(bo99), "us", Better::Lower, direct),
        Figure::new("paced_one_way_max_us", omax, Some(bomax), "us", Better::Lower, direct),
        Figure::new("quic_lockstep_tick_rtt_p50_us", q50, Some(p50), "us", Better::Lower, udp_server)
            .note(format!(
                "{n_quic} ticks; --transport quic: QUIC DATAGRAM frames over TLS 1.3, one connection per user (users on tokio, the UDP users on std sockets); max {qmax:.0} us"
            )),
        Figure::new("quic_lockstep_tick_rtt_p99_us", q99, Some(p99), "us", Better::Lower, udp_server),
    ])
}
