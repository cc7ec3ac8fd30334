//! `hapticnet loadgen`: N real-time sessions at 1 kHz against one server, many
//! simulated users on few threads.
//!
//! Every user has its own UDP socket (the server binds a slot to a source
//! address). `--threads` sender threads each own whole sessions and a 1 ms
//! `timerfd` (nanosecond deadlines): on every expiry they send each user's uplink
//! and note its send instant in a shared lock-free slot. One receiver thread waits
//! on all sockets with `epoll` and drains each ready socket with `recvmmsg`
//! (batched receive), so replies are timestamped while the senders are still
//! sending. The RTT of a user's tick is the downlink's arrival minus that user's
//! uplink send; a reply is *late* when it arrives more than one period after the
//! uplink, or never. Server CPU comes from
//! `/proc/<pid>/stat` (utime + stime) over the measured window, divided by the
//! datagrams the server handled (2 in + 2 out per session tick).
//!
//! Right after each server measurement the same users drive the bare relay floor
//! ([`floor`]: a `recvmmsg`/`sendmmsg` loop that only patches the kind byte), so the
//! server's ns per datagram stands beside the least any server could cost on this
//! machine, from the same run; both are also given as sessions per core (a session is
//! 4000 datagrams/s).

mod floor;

use super::child_server::ServerProc;
use anyhow::{bail, Context, Result};
use clap::Args;
use protocol::*;
use std::net::{SocketAddr, UdpSocket};
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Arguments of `loadgen`.
#[derive(Debug, Args)]
pub struct LoadgenArgs {
    /// Session counts to try, comma-separated.
    #[arg(long, default_value = "10,50,100,150,200,300")]
    pub sessions: String,
    /// Measured seconds per session count (after 0.2 s of warm-up).
    #[arg(long, default_value_t = 3.0)]
    pub seconds: f64,
    /// Sender threads (one more thread receives every reply).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Ticks remembered per user for matching replies.
const RING: usize = 256;
/// Datagrams per `recvmmsg` call.
const BATCH: usize = 16;

/// Spawns the real-time server the sessions run against, for `ticks` ticks of 1 ms.
fn spawn_server(ticks: u64) -> Result<(ServerProc, SocketAddr)> {
    let args = [
        "--mode=realtime".to_string(),
        "--period=0.001".to_string(),
        format!("--duration={}", ticks as f64 / 1000.0),
    ];
    let (p, a, _) = super::child_server::spawn("loadgen", "udp", &args)?;
    Ok((p, a))
}

/// utime + stime of `pid`, seconds.
fn cpu_seconds(pid: u32) -> Result<f64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat"))?;
    // Fields after the parenthesised command name; utime and stime are fields 14, 15.
    let rest = s.rsplit_once(')').context("stat format")?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ut: f64 = f.get(11).context("utime")?.parse()?;
    let st: f64 = f.get(12).context("stime")?.parse()?;
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    Ok((ut + st) / hz.max(1.0))
}

/// One simulated user.
struct User {
    sock: UdpSocket,
    /// Header fields and sequence numbers of this user's packets.
    out: Outbox,
}

impl User {
    fn send(&mut self, tick: u64, m: Message, tx: &mut [u8]) -> std::io::Result<()> {
        let p = self.out.packet(tick, m);
        let n = encode_into(&p, tx).map_err(|e| std::io::Error::other(e.to_string()))?;
        self.sock.send(&tx[..n]).map(|_| ())
    }
}

fn recv_kind(sock: &UdpSocket, kind: MessageKind, rx: &mut [u8]) -> Result<Packet> {
    let until = Instant::now() + Duration::from_secs(3);
    loop {
        match sock.recv(rx) {
            Ok(n) => {
                let p = decode(&rx[..n])?;
                if p.kind() == kind {
                    return Ok(p);
                }
                if let Message::Reject(r) = &p.message {
                    bail!("server rejected: {:?} {}", r.reason, r.text);
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                if Instant::now() > until {
                    bail!("no {kind:?} from the server");
                }
                std::thread::sleep(Duration::from_micros(200));
            }
            Err(e) => return Err(e.into()),
        }
    }
}

/// Creates and joins `n` sessions (ids from `first_id`), waits for every Start.
fn join_all(server: SocketAddr, first_id: u64, n: usize) -> Result<Vec<User>> {
    let mut users = Vec::with_capacity(2 * n);
    let mut tx = vec![0u8; MAX_PACKET_LEN];
    let mut rx = vec![0u8; 2048];
    for s in 0..n as u64 {
        for (sender, slot) in [
            (Sender::User1, SlotRequest::One),
            (Sender::User2, SlotRequest::Two),
        ] {
            let sock = UdpSocket::bind("127.0.0.1:0")?;
            sock.connect(server)?;
            sock.set_nonblocking(true)?;
            let mut u = User {
                sock,
                out: Outbox {
                    sender,
                    session_id: first_id + s,
                    config_hash: 0,
                    next_seq: 0,
                },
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
            u.send(0, join(Vec::new()), &mut tx)?;
            let Message::Retry(r) = recv_kind(&u.sock, MessageKind::Retry, &mut rx)?.message else {
                bail!("no Retry from the server");
            };
            u.send(0, join(r.cookie.to_vec()), &mut tx)?;
            let w = recv_kind(&u.sock, MessageKind::Welcome, &mut rx)?;
            u.out.config_hash = w.header.config_hash;
            users.push(u);
        }
    }
    // Tick 0 is at the Start instant, as for a real client: the server refuses
    // real-time ticks claimed ahead of its own clock (+20 ms), and the last session's
    // Start names an instant 50 ms after its Join.
    let mut start_us = 0u64;
    for u in &users {
        if let Message::Start(st) = recv_kind(&u.sock, MessageKind::Start, &mut rx)?.message {
            start_us = start_us.max(st.start_unix_us);
        }
    }
    let now_us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64);
    std::thread::sleep(Duration::from_micros(
        start_us.saturating_sub(now_us).min(1_000_000),
    ));
    Ok(users)
}

/// Send instants shared between a sender and the receiver: per user and ring slot,
/// `(tick << 44) | ns since the run's origin`, 0 = nothing pending.
struct Pending {
    slots: Vec<AtomicU64>,
}

const NS_BITS: u32 = 44;

impl Pending {
    fn new(users: usize) -> Pending {
        Pending {
            slots: (0..users * RING).map(|_| AtomicU64::new(0)).collect(),
        }
    }
    fn slot(&self, user: usize, tick: u64) -> &AtomicU64 {
        &self.slots[user * RING + (tick as usize) % RING]
    }
}

fn pack(tick: u64, ns: u64) -> u64 {
    (tick << NS_BITS) | (ns & ((1 << NS_BITS) - 1)) | 1
}

fn unpack(v: u64) -> (u64, u64) {
    (v >> NS_BITS, v & ((1 << NS_BITS) - 1))
}

/// Counters of the senders.
#[derive(Default)]
struct SendResult {
    expected: u64,
    lost: u64,
    timer_overruns: u64,
    errors: u64,
}

fn check(rc: libc::c_int, what: &str) -> Result<libc::c_int> {
    if rc < 0 {
        bail!("{what}: {}", std::io::Error::last_os_error());
    }
    Ok(rc)
}

/// Sends the uplinks of `users[range]` on a 1 ms `timerfd` grid for `total` ticks.
fn send_loop(
    users: &mut [User],
    first: usize,
    pending: &Pending,
    origin: Instant,
    warm: u64,
    total: u64,
) -> Result<SendResult> {
    let mut res = SendResult::default();
    let mut tx = vec![0u8; MAX_PACKET_LEN];
    // SAFETY: timerfd syscalls on a descriptor this function creates and closes;
    // the pointers point to live locals of the right type.
    let tfd = unsafe {
        let tfd = check(
            libc::timerfd_create(libc::CLOCK_MONOTONIC, libc::TFD_CLOEXEC),
            "timerfd_create",
        )?;
        let ms = libc::timespec {
            tv_sec: 0,
            tv_nsec: 1_000_000,
        };
        let spec = libc::itimerspec {
            it_interval: ms,
            it_value: ms,
        };
        check(
            libc::timerfd_settime(tfd, 0, &spec, std::ptr::null_mut()),
            "timerfd_settime",
        )?;
        tfd
    };
    for tick in 0..total {
        let mut exp = 0u64;
        // SAFETY: reads 8 bytes into a u64 from the timerfd created above.
        let r = unsafe { libc::read(tfd, (&mut exp as *mut u64).cast(), 8) };
        if r == 8 && exp > 1 {
            res.timer_overruns += exp - 1;
        }
        for (i, u) in users.iter_mut().enumerate() {
            let up = Message::Uplink(Uplink {
                scheme: Default::default(),
                x: [1e-3, 0.0, 0.0],
                y: [0.5, 0.0, 0.0],
                flags: 0,
            });
            let ns = origin.elapsed().as_nanos() as u64;
            let old = pending
                .slot(first + i, tick)
                .swap(pack(tick, ns), Ordering::AcqRel);
            if old != 0 && unpack(old).0 >= warm {
                res.lost += 1;
            }
            if u.send(tick, up, &mut tx).is_err() {
                res.errors += 1;
            }
            if tick >= warm {
                res.expected += 1;
            }
        }
    }
    // SAFETY: closes the descriptor created above.
    unsafe { libc::close(tfd) };
    Ok(res)
}

/// What the receiver measured.
#[derive(Default)]
struct RecvResult {
    rtt_us: Vec<f64>,
    late: u64,
    errors: u64,
}

/// Receives every user's downlinks (epoll + recvmmsg) until `stop` is set, then
/// 50 ms more.
fn recv_loop(
    fds: &[libc::c_int],
    pending: &Pending,
    origin: Instant,
    warm: u64,
    stop: &AtomicBool,
) -> Result<RecvResult> {
    let mut res = RecvResult::default();
    // SAFETY: epoll and recvmmsg on descriptors owned by the caller for the whole
    // call; every pointer passed points to a live, correctly sized local buffer.
    unsafe {
        let ep = check(libc::epoll_create1(libc::EPOLL_CLOEXEC), "epoll_create1")?;
        for (i, &fd) in fds.iter().enumerate() {
            let mut ev = libc::epoll_event {
                events: libc::EPOLLIN as u32,
                u64: i as u64,
            };
            check(
                libc::epoll_ctl(ep, libc::EPOLL_CTL_ADD, fd, &mut ev),
                "epoll_ctl",
            )?;
        }
        let mut bufs = vec![[0u8; 256]; BATCH];
        let mut iov: Vec<libc::iovec> = bufs
            .iter_mut()
            .map(|b| libc::iovec {
                iov_base: b.as_mut_ptr().cast(),
                iov_len: b.len(),
            })
            .collect();
        let mut hdrs: Vec<libc::mmsghdr> = iov
            .iter_mut()
            .map(|v| {
                let mut h: libc::mmsghdr = std::mem::zeroed();
                h.msg_hdr.msg_iov = v;
                h.msg_hdr.msg_iovlen = 1;
                h
            })
            .collect();
        let mut events = vec![libc::epoll_event { events: 0, u64: 0 }; 512];
        let mut stop_at: Option<Instant> = None;
        loop {
            if stop_at.is_none() && stop.load(Ordering::Acquire) {
                stop_at = Some(Instant::now());
            }
            if stop_at.is_some_and(|t| t.elapsed() > Duration::from_millis(50)) {
                break;
            }
            let n = libc::epoll_wait(ep, events.as_mut_ptr(), events.len() as i32, 5);
            if n < 0 {
                let e = std::io::Error::last_os_error();
                if e.kind() == std::io::ErrorKind::Interrupted {
                    continue;
                }
                libc::close(ep);
                bail!("epoll_wait: {e}");
            }
            for e in &events[..n as usize] {
                let user = e.u64 as usize;
                let Some(&fd) = fds.get(user) else {
                    continue;
                };
                loop {
                    let got = libc::recvmmsg(
                        fd,
                        hdrs.as_mut_ptr(),
                        BATCH as u32,
                        libc::MSG_DONTWAIT,
                        std::ptr::null_mut(),
                    );
                    if got <= 0 {
                        break;
                    }
                    let now_ns = origin.elapsed().as_nanos() as u64;
                    for (h, b) in hdrs.iter().zip(&bufs).take(got as usize) {
                        let len = (h.msg_len as usize).min(b.len());
                        let Ok((hd, kind)) = decode_header(&b[..len]) else {
                            res.errors += 1;
                            continue;
                        };
                        if kind != MessageKind::Downlink {
                            continue;
                        }
                        let slot = pending.slot(user, hd.tick);
                        let v = slot.load(Ordering::Acquire);
                        let (t, sent_ns) = unpack(v);
                        if v != 0
                            && t == hd.tick
                            && slot
                                .compare_exchange(v, 0, Ordering::AcqRel, Ordering::Relaxed)
                                .is_ok()
                            && hd.tick >= warm
                        {
                            let rtt_ns = now_ns.saturating_sub(sent_ns);
                            res.rtt_us.push(rtt_ns as f64 / 1e3);
                            if rtt_ns > 1_000_000 {
                                res.late += 1;
                            }
                        }
                    }
                    if (got as usize) < BATCH {
                        break;
                    }
                }
            }
        }
        libc::close(ep);
    }
    Ok(res)
}

/// One point of the curve.
struct Point {
    sessions: usize,
    late_pct: f64,
    p50_us: f64,
    p99_us: f64,
    max_us: f64,
    server_cpu_pct: f64,
    server_ns_per_packet: f64,
    /// The bare relay floor ([`floor`]) under the same users, same run: ns per
    /// datagram, and its late-reply %.
    floor_ns_per_packet: f64,
    floor_late_pct: f64,
    overruns: u64,
}

/// What one drive of the users measured.
struct Drive {
    sent: SendResult,
    recvd: RecvResult,
    pending: Pending,
    wall_s: f64,
}

/// Drives `users` for `warm + ticks` ticks on the sender threads and the receiver,
/// while `during` runs on its own thread (the floor relay, or nothing) until the
/// drive ends; returns the drive and what `during` returned.
fn drive<T: Send>(
    users: &mut [User],
    a: &LoadgenArgs,
    warm: u64,
    total: u64,
    during: impl FnOnce(&AtomicBool) -> T + Send,
) -> Result<(Drive, T)> {
    let n = users.len() / 2;
    let fds: Vec<libc::c_int> = users.iter().map(|u| u.sock.as_raw_fd()).collect();
    let pending = Pending::new(users.len());
    let stop = AtomicBool::new(false);
    let stop_during = AtomicBool::new(false);
    let origin = Instant::now();
    let threads = a.threads.clamp(1, n.max(1));
    // Whole sessions per sender thread.
    let per = n.div_ceil(threads) * 2;
    let t0 = Instant::now();
    let (sent, recvd, t) = std::thread::scope(|sc| -> Result<(SendResult, RecvResult, T)> {
        let bg = sc.spawn(|| during(&stop_during));
        let rx = sc.spawn(|| recv_loop(&fds, &pending, origin, warm, &stop));
        let senders: Vec<_> = users
            .chunks_mut(per.max(2))
            .enumerate()
            .map(|(k, chunk)| {
                let pending = &pending;
                sc.spawn(move || send_loop(chunk, k * per, pending, origin, warm, total))
            })
            .collect();
        let mut sent = SendResult::default();
        let mut first_err = None;
        for h in senders {
            match h.join() {
                Ok(Ok(r)) => {
                    sent.expected += r.expected;
                    sent.lost += r.lost;
                    sent.timer_overruns += r.timer_overruns;
                    sent.errors += r.errors;
                }
                Ok(Err(e)) => first_err = first_err.or(Some(e)),
                Err(_) => first_err = first_err.or(Some(anyhow::anyhow!("sender panicked"))),
            }
        }
        stop.store(true, Ordering::Release);
        let recvd = rx
            .join()
            .map_err(|_| anyhow::anyhow!("receiver panicked"))?;
        stop_during.store(true, Ordering::Release);
        let t = bg
            .join()
            .map_err(|_| anyhow::anyhow!("relay thread panicked"))?;
        let recvd = recvd?;
        match first_err {
            Some(e) => Err(e),
            None => Ok((sent, recvd, t)),
        }
    })?;
    let wall_s = t0.elapsed().as_secs_f64();
    Ok((
        Drive {
            sent,
            recvd,
            pending,
            wall_s,
        },
        t,
    ))
}

/// Replies never received (uplinks still pending after the drive).
fn unanswered(pending: &Pending, warm: u64) -> u64 {
    pending
        .slots
        .iter()
        .map(|s| s.load(Ordering::Acquire))
        .filter(|&v| v != 0 && unpack(v).0 >= warm)
        .count() as u64
}

/// `n` sessions' users talking to the floor relay at `addr` (no Join: the floor
/// answers any datagram).
fn floor_users(addr: SocketAddr, n: usize) -> Result<Vec<User>> {
    let mut users = Vec::with_capacity(2 * n);
    for s in 0..n as u64 {
        for sender in [Sender::User1, Sender::User2] {
            let sock = UdpSocket::bind("127.0.0.1:0")?;
            sock.connect(addr)?;
            sock.set_nonblocking(true)?;
            users.push(User {
                sock,
                out: Outbox {
                    sender,
                    session_id: 1000 + s,
                    config_hash: 0,
                    next_seq: 1,
                },
            });
        }
    }
    Ok(users)
}

/// The floor under `n` sessions: (ns per datagram it moved, late-reply %).
fn measure_floor(n: usize, a: &LoadgenArgs, warm: u64, total: u64) -> Result<(f64, f64)> {
    let relay = floor::Floor::bind()?;
    let mut users = floor_users(relay.addr, n)?;
    let (d, r) = drive(&mut users, a, warm, total, |stop| relay.run(stop))?;
    let (cpu_s, moved) = r?;
    let late = d.recvd.late + d.sent.lost + unanswered(&d.pending, warm);
    Ok((
        cpu_s * 1e9 / moved.max(1) as f64,
        100.0 * late as f64 / d.sent.expected.max(1) as f64,
    ))
}

fn measure(n: usize, a: &LoadgenArgs) -> Result<Point> {
    let warm = 200u64;
    let ticks = (a.seconds * 1000.0).round() as u64;
    let total = warm + ticks;
    let (srv, addr) = spawn_server(total + 2000)?;
    let pid = srv.0.id();
    let mut users = join_all(addr, 1000, n)?;
    let cpu0 = cpu_seconds(pid)?;
    let (d, ()) = drive(&mut users, a, warm, total, |_| ())?;
    let cpu = cpu_seconds(pid)? - cpu0;
    drop(srv);
    let Drive {
        sent,
        recvd,
        pending,
        wall_s: wall,
    } = d;
    let unanswered = unanswered(&pending, warm);
    let mut rtt = recvd.rtt_us;
    rtt.sort_by(|a, b| a.total_cmp(b));
    let q = |f: f64| super::bench::pct(&rtt, f);
    let late = recvd.late + sent.lost + unanswered;
    // Datagrams the server handled: 2 uplinks + 2 downlinks per session tick.
    let packets = 4.0 * n as f64 * total as f64;
    if sent.errors + recvd.errors > 0 {
        tracing::warn!(
            "{n} sessions: {} uplinks failed to send, {} replies did not decode \
             (counted as late when unanswered)",
            sent.errors,
            recvd.errors
        );
    }
    // The floor right after, under the same users and load generator.
    let (floor_ns, floor_late) = measure_floor(n, a, warm, total)?;
    Ok(Point {
        sessions: n,
        late_pct: 100.0 * late as f64 / sent.expected.max(1) as f64,
        p50_us: q(0.5),
        p99_us: q(0.99),
        max_us: q(1.0),
        server_cpu_pct: 100.0 * cpu / wall,
        server_ns_per_packet: cpu * 1e9 / packets,
        floor_ns_per_packet: floor_ns,
        floor_late_pct: floor_late,
        overruns: sent.timer_overruns,
    })
}

/// Runs `loadgen`.
pub fn run(a: &LoadgenArgs) -> Result<std::process::ExitCode> {
    let ns: Vec<usize> = a
        .sessions
        .split(',')
        .map(|s| s.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .context("--sessions: comma-separated integers")?;
    anyhow::ensure!(
        a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= 3600.0,
        "--seconds must be in (0, 3600]"
    );
    let mut pts = Vec::new();
    if !a.json {
        println!(
            "{:>8} {:>8} {:>9} {:>9} {:>9} {:>10} {:>12} {:>9} {:>10} {:>12} {:>10} {:>12}",
            "sessions",
            "late %",
            "p50 us",
            "p99 us",
            "max us",
            "server %",
            "ns/packet",
            "overruns",
            "floor ns",
            "floor late %",
            "sess/core",
            "floor s/core"
        );
    }
    for &n in &ns {
        if n == 0 {
            continue;
        }
        let p = measure(n, a)?;
        if !a.json {
            println!(
                "{:>8} {:>8.3} {:>9.0} {:>9.0} {:>9.0} {:>10.1} {:>12.0} {:>9} {:>10.0} {:>12.3} {:>10.0} {:>12.0}",
                p.sessions,
                p.late_pct,
                p.p50_us,
                p.p99_us,
                p.max_us,
                p.server_cpu_pct,
                p.server_ns_per_packet,
                p.overruns,
                p.floor_ns_per_packet,
                p.floor_late_pct,
                floor::sessions_per_core(p.server_ns_per_packet),
                floor::sessions_per_core(p.floor_ns_per_packet)
            );
        }
        pts.push(p);
    }
    let ok = |p: &&Point| p.late_pct <= 1.0 && p.p99_us <= 500.0;
    let best = pts.iter().filter(ok).map(|p| p.sessions).max();
    if a.json {
        let curve: Vec<_> = pts
            .iter()
            .map(|p| {
                serde_json::json!({
                    "sessions": p.sessions, "late_pct": p.late_pct, "p50_us": p.p50_us,
                    "p99_us": p.p99_us, "max_us": p.max_us, "server_cpu_pct": p.server_cpu_pct,
                    "server_ns_per_packet": p.server_ns_per_packet, "timer_overruns": p.overruns,
                    "floor_ns_per_packet": p.floor_ns_per_packet, "floor_late_pct": p.floor_late_pct,
                    "server_sessions_per_core": floor::sessions_per_core(p.server_ns_per_packet),
                    "floor_sessions_per_core": floor::sessions_per_core(p.floor_ns_per_packet),
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::json!({"curve": curve, "largest_ok_sessions": best, "threads": a.threads})
        );
    } else {
        println!(
            "largest N with <= 1 % late and p99 <= 500 us ({} load thread(s)): {} (target >= 200)",
            a.threads,
            best.map_or("none".to_string(), |n| n.to_string())
        );
        // The target in datagram terms: 200 sessions are 800 000 datagrams/s.
        if let Some(p) = pts.iter().max_by_key(|p| p.sessions) {
            let need = |ns: f64| 200.0 * 4000.0 * ns * 1e-9;
            println!(
                "200 sessions = 800 000 datagrams/s: {:.2} cores at the server's {:.0} ns/datagram, {:.2} at the bare relay floor's {:.0} ns (measured at {} sessions; this VM has 2 shared vCPUs, and the load generator runs on them too)",
                need(p.server_ns_per_packet),
                p.server_ns_per_packet,
                need(p.floor_ns_per_packet),
                p.floor_ns_per_packet,
                p.sessions
            );
        }
    }
    Ok(std::process::ExitCode::SUCCESS)
}
