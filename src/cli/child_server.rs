//! A `hapticnet server` child process on 127.0.0.1:0 for `bench` and `loadgen`:
//! spawned from this binary, its address (and with QUIC its certificate fingerprint)
//! read from its first stdout lines, killed and its recording directory removed on
//! drop.

use anyhow::{Context, Result};
use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};

/// The spawned server; killed, reaped and its `--out` directory removed when dropped.
pub struct ServerProc(pub Child, PathBuf);

impl Drop for ServerProc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
        let _ = std::fs::remove_dir_all(&self.1);
    }
}

/// Spawns `hapticnet server --transport=TRANSPORT --listen=127.0.0.1:0 ARGS…`, recording
/// to a temporary directory named after `tag`. Returns the process, the address it
/// listens on and, with `transport == "quic"`, the SHA-256 it printed.
pub fn spawn(
    tag: &str,
    transport: &str,
    args: &[String],
) -> Result<(ServerProc, SocketAddr, Option<String>)> {
    let exe = std::env::current_exe().context("locate own binary")?;
    let out = std::env::temp_dir().join(format!("hapticnet-{tag}-{}", std::process::id()));
    let mut cmd = Command::new(exe);
    super::children::die_with_parent(&mut cmd);
    let mut child = cmd
        .arg("server")
        .arg(format!("--transport={transport}"))
        .arg("--listen=127.0.0.1:0")
        .arg(format!("--out={}", out.display()))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .context("spawn server")?;
    let stdout = child.stdout.take().context("server stdout")?;
    let guard = ServerProc(child, out);
    let mut r = BufReader::new(stdout);
    let mut line = String::new();
    r.read_line(&mut line)?;
    let addr = line
        .trim()
        .strip_prefix("listening ")
        .with_context(|| format!("server said '{}'", line.trim()))?
        .parse()?;
    let mut pin = None;
    if transport == "quic" {
        let mut line = String::new();
        r.read_line(&mut line)?;
        let hex = line
            .trim()
            .strip_prefix("cert-sha256 ")
            .with_context(|| format!("server said '{}'", line.trim()))?;
        pin = Some(hex.to_string());
    }
    Ok((guard, addr, pin))
}
