//! End-to-end tests of `hapticnet netem`: the real binary between a UDP client
//! and an echo server on 127.0.0.1. No timing assertions: with a fixed seed and
//! loopback's in-order delivery, which packets are lost, duplicated or
//! corrupted is decided by the model alone, so the test predicts the exact
//! bytes that come back with the sans-IO `netem::Link` and compares.

use netem::proxy::direction_seeds;
use netem::{Link, NetemConfig};
use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The proxy process; killed on drop.
struct Proxy {
    child: Child,
    addr: SocketAddr,
    lines: mpsc::Receiver<String>,
}

impl Drop for Proxy {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Proxy {
    fn start(forward: SocketAddr, args: &[&str]) -> Proxy {
        let mut child = Command::new(env!("CARGO_BIN_EXE_hapticnet"))
            .args(["netem", "--listen", "127.0.0.1:0", "--forward"])
            .arg(forward.to_string())
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn hapticnet netem");
        let out = child.stdout.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines() {
                let Ok(l) = l else { break };
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        let first = lines
            .recv_timeout(Duration::from_secs(20))
            .expect("proxy printed nothing");
        let addr = first
            .strip_prefix("listening ")
            .unwrap_or_else(|| panic!("unexpected first line '{first}'"))
            .parse()
            .unwrap();
        Proxy { child, addr, lines }
    }

    fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on our own child's pid.
        let rc = unsafe { libc::kill(self.child.id() as i32, sig) };
        assert_eq!(rc, 0);
    }

    /// Lines up to and including the first one starting with `prefix`.
    fn read_until(&self, prefix: &str) -> Vec<String> {
        let mut got = Vec::new();
        loop {
            match self.lines.recv_timeout(Duration::from_secs(20)) {
                Ok(l) => {
                    let done = l.starts_with(prefix);
                    got.push(l);
                    if done {
                        return got;
                    }
                }
                Err(_) => panic!("no '{prefix}' line; got {got:?}"),
            }
        }
    }

    /// SIGTERM, then the final statistics as `"up"/"down"/"proxy" -> key -> value`.
    fn stop(mut self) -> HashMap<String, HashMap<String, String>> {
        self.signal(libc::SIGTERM);
        let lines = self.read_until("final proxy");
        let status = self.child.wait().unwrap();
        assert!(status.success(), "exit status {status}");
        stats_of(&lines, "final")
    }
}

/// Parses `PREFIX DIR k=v k=v` lines.
fn stats_of(lines: &[String], prefix: &str) -> HashMap<String, HashMap<String, String>> {
    let mut m = HashMap::new();
    for l in lines {
        let mut w = l.split_whitespace();
        if w.next() != Some(prefix) {
            continue;
        }
        let dir = w.next().unwrap().to_string();
        let kv = w
            .filter_map(|x| x.split_once('='))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        m.insert(dir, kv);
    }
    m
}

fn num(m: &HashMap<String, HashMap<String, String>>, dir: &str, key: &str) -> f64 {
    m[dir][key]
        .parse()
        .unwrap_or_else(|_| panic!("{dir} {key}"))
}

/// An echo server on 127.0.0.1:0, stopped on drop.
struct Echo {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
}

impl Echo {
    fn start() -> Echo {
        let s = UdpSocket::bind("127.0.0.1:0").unwrap();
        s.set_read_timeout(Some(Duration::from_millis(50))).unwrap();
        let addr = s.local_addr().unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let st = stop.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 2048];
            let end = Instant::now() + Duration::from_secs(120);
            while !st.load(Ordering::Relaxed) && Instant::now() < end {
                if let Ok((n, from)) = s.recv_from(&mut buf) {
                    let _ = s.send_to(&buf[..n], from);
                }
            }
        });
        Echo { addr, stop }
    }
}

impl Drop for Echo {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// Payload of packet `i`: its number and a recognisable pattern, 64 bytes.
fn payload(i: u32) -> Vec<u8> {
    let mut p = i.to_le_bytes().to_vec();
    p.extend((0..60u8).map(|k| k.wrapping_mul(7).wrapping_add(i as u8)));
    p
}

/// Sends `payloads` from a fresh socket (paced gently) while a second thread
/// collects up to `want` replies, giving up after 10 s of silence. (Reading
/// concurrently matters: a burst of replies left unread overflows the socket's
/// receive buffer.)
fn exchange(proxy: SocketAddr, payloads: &[Vec<u8>], want: usize) -> Vec<Vec<u8>> {
    let c = UdpSocket::bind("127.0.0.1:0").unwrap();
    c.connect(proxy).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let r = c.try_clone().unwrap();
    let reader = std::thread::spawn(move || {
        let mut got = Vec::new();
        let mut buf = [0u8; 2048];
        while got.len() < want {
            match r.recv(&mut buf) {
                Ok(n) => got.push(buf[..n].to_vec()),
                Err(_) => break,
            }
        }
        got
    });
    for p in payloads {
        c.send(p).unwrap();
        std::thread::sleep(Duration::from_micros(200));
    }
    reader.join().unwrap()
}

/// What the model says comes back: `up` on the way out, `down` on the echo.
/// Arrival times are irrelevant for links without delay, rate or limit effects.
/// Both links after the prediction, for their statistics.
type Links = (Link<Vec<u8>>, Link<Vec<u8>>);

fn predict(up: &str, down: &str, seed: u64, payloads: &[Vec<u8>]) -> (Vec<Vec<u8>>, Links) {
    let (su, sd) = direction_seeds(seed);
    let mut up: Link<Vec<u8>> = Link::new(NetemConfig::parse(up).unwrap(), su);
    let mut down: Link<Vec<u8>> = Link::new(NetemConfig::parse(down).unwrap(), sd);
    let mut out = Vec::new();
    for p in payloads {
        up.enqueue(0, p.clone());
        while let Some(d) = up.poll(0) {
            down.enqueue(0, d.packet);
            while let Some(e) = down.poll(0) {
                out.push(e.packet);
            }
        }
    }
    (out, (up, down))
}

#[test]
fn loss_duplicate_and_corruption_match_the_model_exactly() {
    let seed = 7u64;
    let (up, down) = ("loss 20%", "duplicate 10% corrupt 5%");
    let echo = Echo::start();
    let log = std::env::temp_dir().join(format!("hapticnet-netem-{}.log", std::process::id()));
    let proxy = Proxy::start(
        echo.addr,
        &[
            "--up",
            up,
            "--down",
            down,
            "--seed",
            &seed.to_string(),
            "--log",
            log.to_str().unwrap(),
        ],
    );
    let payloads: Vec<Vec<u8>> = (0..300).map(payload).collect();
    let (expected, (mu, md)) = predict(up, down, seed, &payloads);
    let got = exchange(proxy.addr, &payloads, expected.len());
    assert_eq!(
        got.len(),
        expected.len(),
        "seed {seed}: {} replies, model says {}",
        got.len(),
        expected.len()
    );
    for (k, (g, e)) in got.iter().zip(&expected).enumerate() {
        assert_eq!(g, e, "seed {seed}: reply {k} differs from the model");
    }
    let s = proxy.stop();
    let (u, d) = (mu.stats(), md.stats());
    assert_eq!(num(&s, "up", "received"), 300.0, "seed {seed}");
    assert_eq!(
        num(&s, "up", "dropped_random"),
        u.dropped_random as f64,
        "seed {seed}"
    );
    assert_eq!(
        num(&s, "down", "duplicated"),
        d.duplicated as f64,
        "seed {seed}"
    );
    assert_eq!(
        num(&s, "down", "corrupted"),
        d.corrupted as f64,
        "seed {seed}"
    );
    assert_eq!(
        num(&s, "down", "sent"),
        expected.len() as f64,
        "seed {seed}"
    );
    assert_eq!(num(&s, "proxy", "clients"), 1.0);
    // Coarse sanity of the model itself for this seed.
    assert!(
        (30..=90).contains(&u.dropped_random),
        "seed {seed}: {}",
        u.dropped_random
    );
    assert!(d.duplicated > 0 && d.corrupted > 0, "seed {seed}");
    // The log has one line per drop, duplicate and corruption.
    let text = std::fs::read_to_string(&log).unwrap();
    let _ = std::fs::remove_file(&log);
    let count = |needle: &str| text.lines().filter(|l| l.contains(needle)).count() as u64;
    assert_eq!(count(" drop random"), u.dropped_random, "seed {seed}");
    assert_eq!(count(" duplicate"), d.duplicated, "seed {seed}");
    assert_eq!(count(" corrupt byte="), d.corrupted, "seed {seed}");
    assert!(
        text.starts_with("client 0 127.0.0.1:"),
        "{}",
        &text[..text.len().min(80)]
    );
}

#[test]
fn delay_keeps_order_and_content_and_sigusr1_reports() {
    let seed = 3u64;
    let echo = Echo::start();
    let proxy = Proxy::start(
        echo.addr,
        &["--up", "delay 20ms", "--down", "delay 5ms", "--seed", "3"],
    );
    let payloads: Vec<Vec<u8>> = (0..50).map(payload).collect();
    let got = exchange(proxy.addr, &payloads, 50);
    assert_eq!(got, payloads, "seed {seed}: order or content changed");
    proxy.signal(libc::SIGUSR1);
    let report = stats_of(&proxy.read_until("stats proxy"), "stats");
    assert_eq!(num(&report, "up", "received"), 50.0);
    assert_eq!(num(&report, "down", "sent"), 50.0);
    let s = proxy.stop();
    // The model's scheduled delay (not wall-clock): 20 ms to 3 significant digits.
    let p50 = num(&s, "up", "delay_us_p50");
    assert!((p50 - 20_000.0).abs() <= 20.0, "up delay p50 {p50} µs");
    let p50 = num(&s, "down", "delay_us_p50");
    assert!((p50 - 5_000.0).abs() <= 5.0, "down delay p50 {p50} µs");
    assert_eq!(num(&s, "up", "dropped"), 0.0);
}

#[test]
fn two_clients_get_their_own_replies() {
    let echo = Echo::start();
    let proxy = Proxy::start(echo.addr, &["--up", "delay 1ms", "--max-clients", "2"]);
    let a: Vec<Vec<u8>> = (0..20).map(payload).collect();
    let b: Vec<Vec<u8>> = (1000..1020).map(payload).collect();
    let (pa, pb) = (proxy.addr, proxy.addr);
    let ta = std::thread::spawn(move || exchange(pa, &a, 20));
    let tb = std::thread::spawn(move || exchange(pb, &b, 20));
    assert_eq!(ta.join().unwrap(), (0..20).map(payload).collect::<Vec<_>>());
    assert_eq!(
        tb.join().unwrap(),
        (1000..1020).map(payload).collect::<Vec<_>>()
    );
    let s = proxy.stop();
    assert_eq!(num(&s, "proxy", "clients"), 2.0);
    assert_eq!(num(&s, "up", "sent"), 40.0);
}

#[test]
fn bad_syntax_is_a_clear_error_not_a_panic() {
    for (flag, spec, needle) in [
        ("--up", "delay 10", "needs a unit"),
        ("--down", "loss 150%", "between 0% and 100%"),
        ("--up", "reorder 10%", "needs a non-zero delay"),
        ("--up", "warp 9", "unknown keyword 'warp'"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_hapticnet"))
            .args([
                "netem",
                "--listen",
                "127.0.0.1:0",
                "--forward",
                "127.0.0.1:9",
                flag,
                spec,
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{spec}: {err}");
        assert!(err.contains(needle), "{spec}: {err}");
        assert!(!err.contains("panicked"), "{spec}: {err}");
    }
}
