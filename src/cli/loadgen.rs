//! `hapticnet loadgen`: N real-time sessions at 1 kHz against one server, many
//! simulated users on few threads.
//!
//! Each thread owns a share of the users (two UDP sockets per session, each bound
//! to its own port because the server binds a slot to a source address), one
//! `epoll` set and one 1 ms `timerfd` (absolute, nanosecond deadlines). On every
//! timer expiry it sends each user's uplink for the tick; on readiness it drains a
//! socket with one `recvmmsg` (batched receive). The RTT of a user's tick is the
//! downlink's arrival minus that user's uplink send; a reply is *late* when it
//! arrives more than one period after the uplink, or never. Server CPU comes from
//! `/proc/<pid>/stat` (utime + stime) over the measured window, divided by the
//! datagrams the server handled (2 in + 2 out per session tick).

use anyhow::{bail, Context, Result};
use clap::Args;
use protocol::*;
use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::os::fd::AsRawFd;
use std::process::{Child, Command, Stdio};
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
    /// Load-generator threads.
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

struct ServerProc(Child, std::path::PathBuf);
impl Drop for ServerProc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
        let _ = std::fs::remove_dir_all(&self.1);
    }
}

fn spawn_server(ticks: u64) -> Result<(ServerProc, SocketAddr)> {
    let exe = std::env::current_exe().context("locate own binary")?;
    let out = std::env::temp_dir().join(format!("hapticnet-loadgen-{}", std::process::id()));
    let mut child = Command::new(exe)
        .arg("server")
        .arg("--listen=127.0.0.1:0")
        .arg(format!("--out={}", out.display()))
        .arg("--mode=realtime")
        .arg("--period=0.001")
        .arg(format!("--duration={}", ticks as f64 / 1000.0))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .context("spawn server")?;
    let stdout = child.stdout.take().context("server stdout")?;
    let guard = ServerProc(child, out);
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line)?;
    let addr = line
        .trim()
        .strip_prefix("listening ")
        .with_context(|| format!("server said '{}'", line.trim()))?
        .parse()?;
    Ok((guard, addr))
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
    sender: Sender,
    session: u64,
    hash: u64,
    seq: u64,
    sent: [Option<Instant>; RING],
    sent_tick: [u64; RING],
}

impl User {
    fn send(&mut self, tick: u64, m: Message, tx: &mut [u8]) -> std::io::Result<()> {
        let p = Packet::new(
            Header {
                sender: self.sender,
                session_id: self.session,
                tick,
                seq: self.seq,
                config_hash: self.hash,
            },
            m,
        );
        self.seq += 1;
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
                sender,
                session: first_id + s,
                hash: 0,
                seq: 0,
                sent: [None; RING],
                sent_tick: [0; RING],
            };
            u.send(
                0,
                Message::Join(Join {
                    requested_slot: slot,
                    token: Vec::new(),
                    client_version: SoftwareVersion::new(0, 1, 0),
                }),
                &mut tx,
            )?;
            let w = recv_kind(&u.sock, MessageKind::Welcome, &mut rx)?;
            u.hash = w.header.config_hash;
            users.push(u);
        }
    }
    for u in &users {
        recv_kind(&u.sock, MessageKind::Start, &mut rx)?;
    }
    Ok(users)
}

/// What one thread measured.
#[derive(Default)]
struct ThreadResult {
    expected: u64,
    rtt_us: Vec<f64>,
    late: u64,
    timer_overruns: u64,
    errors: u64,
}

fn check(rc: libc::c_int, what: &str) -> Result<libc::c_int> {
    if rc < 0 {
        bail!("{what}: {}", std::io::Error::last_os_error());
    }
    Ok(rc)
}

/// Runs `users` at 1 kHz for `warm + measure` ticks from tick 0; replies to the
/// first `warm` ticks are not counted.
fn drive(mut users: Vec<User>, warm: u64, measure: u64) -> Result<ThreadResult> {
    let mut res = ThreadResult::default();
    // SAFETY: plain syscalls on descriptors this function owns; every pointer passed
    // points to a live, correctly sized local.
    unsafe {
        let ep = check(libc::epoll_create1(libc::EPOLL_CLOEXEC), "epoll_create1")?;
        let tfd = check(
            libc::timerfd_create(libc::CLOCK_MONOTONIC, libc::TFD_CLOEXEC),
            "timerfd_create",
        )?;
        let spec = libc::itimerspec {
            it_interval: libc::timespec {
                tv_sec: 0,
                tv_nsec: 1_000_000,
            },
            it_value: libc::timespec {
                tv_sec: 0,
                tv_nsec: 1_000_000,
            },
        };
        check(
            libc::timerfd_settime(tfd, 0, &spec, std::ptr::null_mut()),
            "timerfd_settime",
        )?;
        let mut ev = libc::epoll_event {
            events: libc::EPOLLIN as u32,
            u64: u64::MAX,
        };
        check(
            libc::epoll_ctl(ep, libc::EPOLL_CTL_ADD, tfd, &mut ev),
            "epoll_ctl",
        )?;
        for (i, u) in users.iter().enumerate() {
            let mut ev = libc::epoll_event {
                events: libc::EPOLLIN as u32,
                u64: i as u64,
            };
            check(
                libc::epoll_ctl(ep, libc::EPOLL_CTL_ADD, u.sock.as_raw_fd(), &mut ev),
                "epoll_ctl",
            )?;
        }
        let mut tx = vec![0u8; MAX_PACKET_LEN];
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
        let mut events = vec![libc::epoll_event { events: 0, u64: 0 }; 256];
        let total = warm + measure;
        let mut tick: u64 = 0;
        let mut done_at: Option<Instant> = None;
        let period = Duration::from_millis(1);
        loop {
            let n = libc::epoll_wait(ep, events.as_mut_ptr(), events.len() as i32, 5);
            if n < 0 {
                let e = std::io::Error::last_os_error();
                if e.kind() == std::io::ErrorKind::Interrupted {
                    continue;
                }
                bail!("epoll_wait: {e}");
            }
            for e in &events[..n as usize] {
                if e.u64 == u64::MAX {
                    let mut exp = 0u64;
                    libc::read(tfd, (&mut exp as *mut u64).cast(), 8);
                    if exp > 1 {
                        res.timer_overruns += exp - 1;
                    }
                    if tick < total {
                        let now = Instant::now();
                        for u in users.iter_mut() {
                            let slot = (tick as usize) % RING;
                            // A previous reply still pending in this slot is lost.
                            if u.sent[slot].take().is_some() && u.sent_tick[slot] >= warm {
                                res.late += 1;
                            }
                            let up = Message::Uplink(Uplink {
                                x: [1e-3, 0.0, 0.0],
                                y: [0.5, 0.0, 0.0],
                                flags: 0,
                            });
                            if u.send(tick, up, &mut tx).is_err() {
                                res.errors += 1;
                            }
                            u.sent[slot] = Some(now);
                            u.sent_tick[slot] = tick;
                            if tick >= warm {
                                res.expected += 1;
                            }
                        }
                        tick += 1;
                    } else if done_at.is_none() {
                        done_at = Some(Instant::now());
                    }
                    continue;
                }
                let Some(u) = users.get_mut(e.u64 as usize) else {
                    continue;
                };
                loop {
                    let got = libc::recvmmsg(
                        u.sock.as_raw_fd(),
                        hdrs.as_mut_ptr(),
                        BATCH as u32,
                        libc::MSG_DONTWAIT,
                        std::ptr::null_mut(),
                    );
                    if got <= 0 {
                        break;
                    }
                    let now = Instant::now();
                    for h in &hdrs[..got as usize] {
                        let len = h.msg_len as usize;
                        let b = std::slice::from_raw_parts(
                            h.msg_hdr.msg_iov.read().iov_base as *const u8,
                            len,
                        );
                        let Ok((hd, kind)) = decode_header(b) else {
                            res.errors += 1;
                            continue;
                        };
                        if kind != MessageKind::Downlink {
                            continue;
                        }
                        let slot = (hd.tick as usize) % RING;
                        if u.sent_tick[slot] == hd.tick {
                            if let Some(t0) = u.sent[slot].take() {
                                if hd.tick >= warm {
                                    let rtt = now - t0;
                                    res.rtt_us.push(rtt.as_secs_f64() * 1e6);
                                    if rtt > period {
                                        res.late += 1;
                                    }
                                }
                            }
                        }
                    }
                    if (got as usize) < BATCH {
                        break;
                    }
                }
            }
            if done_at.is_some_and(|t| t.elapsed() > Duration::from_millis(50)) {
                break;
            }
        }
        for u in &users {
            for s in 0..RING {
                if u.sent[s].is_some() && u.sent_tick[s] >= warm {
                    res.late += 1;
                }
            }
        }
        libc::close(tfd);
        libc::close(ep);
    }
    drop(users.drain(..));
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
    overruns: u64,
}

fn measure(n: usize, a: &LoadgenArgs) -> Result<Point> {
    let warm = 200u64;
    let ticks = (a.seconds * 1000.0).round() as u64;
    let (srv, addr) = spawn_server(warm + ticks + 2000)?;
    let pid = srv.0.id();
    let users = join_all(addr, 1000, n)?;
    let threads = a.threads.clamp(1, users.len().max(1));
    let mut shares: Vec<Vec<User>> = (0..threads).map(|_| Vec::new()).collect();
    for (i, u) in users.into_iter().enumerate() {
        // Both users of a session on the same thread.
        shares[(i / 2) % threads].push(u);
    }
    let cpu0 = cpu_seconds(pid)?;
    let t0 = Instant::now();
    let handles: Vec<_> = shares
        .into_iter()
        .map(|s| std::thread::spawn(move || drive(s, warm, ticks)))
        .collect();
    let mut all = ThreadResult::default();
    for h in handles {
        let r = h
            .join()
            .map_err(|_| anyhow::anyhow!("load thread panicked"))??;
        all.expected += r.expected;
        all.late += r.late;
        all.timer_overruns += r.timer_overruns;
        all.errors += r.errors;
        all.rtt_us.extend(r.rtt_us);
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = cpu_seconds(pid)? - cpu0;
    drop(srv);
    all.rtt_us.sort_by(|a, b| a.total_cmp(b));
    let q = |f: f64| {
        let v = &all.rtt_us;
        if v.is_empty() {
            f64::NAN
        } else {
            v[((f * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1]
        }
    };
    let (p50, p99, max) = (q(0.5), q(0.99), q(1.0));
    // Datagrams the server handled: 2 uplinks + 2 downlinks per session tick.
    let packets = 4.0 * n as f64 * (warm + ticks) as f64;
    Ok(Point {
        sessions: n,
        late_pct: 100.0 * all.late as f64 / all.expected.max(1) as f64,
        p50_us: p50,
        p99_us: p99,
        max_us: max,
        server_cpu_pct: 100.0 * cpu / wall,
        server_ns_per_packet: cpu * 1e9 / packets,
        overruns: all.timer_overruns,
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
            "{:>8} {:>8} {:>9} {:>9} {:>9} {:>10} {:>12} {:>9}",
            "sessions", "late %", "p50 us", "p99 us", "max us", "server %", "ns/packet", "overruns"
        );
    }
    for &n in &ns {
        if n == 0 {
            continue;
        }
        let p = measure(n, a)?;
        if !a.json {
            println!(
                "{:>8} {:>8.3} {:>9.0} {:>9.0} {:>9.0} {:>10.1} {:>12.0} {:>9}",
                p.sessions,
                p.late_pct,
                p.p50_us,
                p.p99_us,
                p.max_us,
                p.server_cpu_pct,
                p.server_ns_per_packet,
                p.overruns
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
    }
    Ok(std::process::ExitCode::SUCCESS)
}
