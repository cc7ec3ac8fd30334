//! `run --via-proxy`: each client reaches the server through a standalone
//! `hapticnet netem` proxy process (`docs/netem.md`, "The proxy") carrying that
//! client's `--netem-up`/`--netem-down`, instead of the impairment the client runs
//! inside its own process. The model is the same `netem` proxy, with the same seed
//! (user u: `--netem-seed` + u) and one client per proxy (`--max-clients 1`), so
//! the same arrival order meets the same impairments; what differs is the process it
//! runs in (its own scheduling thread, its own sockets). The run directory gets
//! the files the in-process impairment leaves: `netem-userN.log` (the proxy's event
//! log) and `netem-userN.txt` (its link statistics at exit).

use anyhow::{Context, Result};
use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// One running proxy.
pub struct Proxy {
    child: Option<Child>,
    user: u8,
    /// The address the client sends to.
    pub addr: SocketAddr,
    /// The proxy's `final ...` statistics lines, once its stdout closes.
    stats: mpsc::Receiver<Vec<String>>,
}

impl Drop for Proxy {
    fn drop(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Starts user `user`'s proxy in front of `server`: `hapticnet netem --listen
/// 127.0.0.1:0 --forward SERVER --up UP --down DOWN --seed SEED --max-clients 1
/// --log DIR/netem-userN.log`, and waits (at most 10 s) for its `listening ADDR`.
pub fn spawn(
    exe: &Path,
    user: u8,
    server: SocketAddr,
    specs: [Option<&str>; 2],
    seed: u64,
    dir: &Path,
) -> Result<Proxy> {
    let mut cmd = Command::new(exe);
    super::children::die_with_parent(&mut cmd);
    let listen = if server.is_ipv4() {
        "127.0.0.1:0"
    } else {
        "[::1]:0"
    };
    let mut child = cmd
        .args([
            "netem",
            "--listen",
            listen,
            "--forward",
            &server.to_string(),
        ])
        .arg(format!("--up={}", specs[0].unwrap_or("")))
        .arg(format!("--down={}", specs[1].unwrap_or("")))
        .arg(format!("--seed={seed}"))
        .args(["--max-clients", "1", "--log"])
        .arg(dir.join(format!("netem-user{user}.log")))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .with_context(|| format!("spawn user {user}'s netem proxy"))?;
    let out = child.stdout.take().context("proxy stdout")?;
    let (first_tx, first_rx) = mpsc::channel();
    let (stats_tx, stats) = mpsc::channel();
    std::thread::spawn(move || {
        let mut lines = BufReader::new(out).lines();
        let _ = first_tx.send(lines.next().and_then(|l| l.ok()).unwrap_or_default());
        let finals: Vec<String> = lines
            .map_while(|l| l.ok())
            .filter_map(|l| l.strip_prefix("final ").map(str::to_string))
            .collect();
        let _ = stats_tx.send(finals);
    });
    let mut p = Proxy {
        child: Some(child),
        user,
        addr: "127.0.0.1:0".parse().expect("literal"),
        stats,
    };
    let line = first_rx
        .recv_timeout(Duration::from_secs(10))
        .with_context(|| format!("user {user}'s netem proxy did not start within 10 s"))?;
    p.addr = line
        .trim()
        .strip_prefix("listening ")
        .with_context(|| format!("unexpected netem proxy output '{}'", line.trim()))?
        .parse()
        .context("netem proxy address")?;
    Ok(p)
}

impl Proxy {
    /// Stops the proxy (SIGTERM; it prints its final statistics), waits for it (at
    /// most 5 s, then it is killed) and writes the statistics to
    /// `DIR/netem-userN.txt`. Returns a problem to report, if any.
    pub fn stop(mut self, dir: &Path) -> Option<String> {
        let user = self.user;
        let mut child = self.child.take()?;
        super::children::terminate(&child);
        let t = Instant::now();
        let status = loop {
            match child.try_wait() {
                Ok(Some(st)) => break Some(st),
                Ok(None) if t.elapsed() < Duration::from_secs(5) => {
                    std::thread::sleep(Duration::from_millis(20))
                }
                _ => {
                    let _ = child.kill();
                    let _ = child.wait();
                    break None;
                }
            }
        };
        let Some(st) = status else {
            return Some(format!(
                "user {user}'s netem proxy did not stop within 5 s; killed"
            ));
        };
        if !st.success() {
            return Some(format!("user {user}'s netem proxy exited with {st}"));
        }
        let finals = self
            .stats
            .recv_timeout(Duration::from_secs(5))
            .unwrap_or_default();
        if finals.is_empty() {
            return Some(format!(
                "user {user}'s netem proxy printed no final statistics"
            ));
        }
        let path = dir.join(format!("netem-user{user}.txt"));
        std::fs::write(&path, finals.join("\n") + "\n")
            .err()
            .map(|e| format!("write {}: {e}", path.display()))
    }
}
