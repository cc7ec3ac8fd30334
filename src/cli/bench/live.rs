//! Does the live view disturb the 1 kHz loop? (issue #11: "`bench` measures the
//! lateness p99 with and without `--live` in the same run".)
//!
//! Real `hapticnet run` sessions (a server and two real-time clients on loopback,
//! the embedded default config) alternate without and with `--live 127.0.0.1:0`;
//! with it, a subscriber reads the event stream over TCP for the whole run, as a
//! browser would. Each session's lateness comes from its own recordings (`late_us`
//! of both users' rows: how late each tick started after its deadline), so the
//! figure is the clients' tick loop, measured the same way in both arms. The runs
//! alternate (off, on, off, on, …) so that a drift of the machine's load falls on
//! both arms alike.

use super::net::pct;
use super::{Better, Ctx, Figure};
use crate::cli::loop_args::defaults::PERIOD_S;
use anyhow::{bail, Context, Result};
use sim::netloop::record::UserRow;
use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Command, Stdio};

/// Lateness of every tick of one run, µs, its deadline misses (as `check` counts
/// them), and the SSE frames a subscriber read.
struct Arm {
    late_us: Vec<f64>,
    missed: u64,
    frames: u64,
}

/// One `run` of `seconds` into `dir`, with the live view and a subscriber if `live`.
fn one_run(dir: &Path, seconds: u32, live: bool) -> Result<Arm> {
    let exe = std::env::current_exe().context("own executable")?;
    let mut cmd = Command::new(exe);
    cmd.args(["run", "--duration", &seconds.to_string(), "--out"])
        .arg(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::null());
    if live {
        cmd.args(["--live", "127.0.0.1:0"]);
    }
    let mut child = cmd.spawn().context("spawn run")?;
    let mut out = BufReader::new(child.stdout.take().context("run's stdout")?);
    let mut reader = None;
    if live {
        let mut line = String::new();
        let addr = loop {
            line.clear();
            if out.read_line(&mut line)? == 0 {
                let _ = child.wait();
                bail!("run ended before printing its live address");
            }
            if let Some(rest) = line.trim().strip_prefix("live: http://") {
                break rest.trim_end_matches('/').to_string();
            }
        };
        reader = Some(std::thread::spawn(move || -> Result<u64> {
            let mut s = TcpStream::connect(&addr)?;
            s.write_all(b"GET /events HTTP/1.0\r\nAccept: text/event-stream\r\n\r\n")?;
            let mut r = BufReader::new(s);
            let mut line = String::new();
            let mut n = 0u64;
            while r.read_line(&mut line)? > 0 {
                if line.starts_with("data: ") {
                    n += 1;
                    if line.contains("\"done\":true") {
                        break;
                    }
                }
                line.clear();
            }
            Ok(n)
        }));
    }
    // Drain run's stdout so it never blocks on a full pipe.
    std::io::copy(&mut out, &mut std::io::sink())?;
    let status = child.wait()?;
    let frames = match reader {
        Some(h) => h
            .join()
            .map_err(|_| anyhow::anyhow!("SSE reader panicked"))??,
        None => 0,
    };
    if !status.success() {
        bail!(
            "run {} exited with {status} (see {})",
            if live {
                "with --live"
            } else {
                "without --live"
            },
            dir.display()
        );
    }
    let (mut late_us, mut missed) = (Vec::new(), 0);
    for (i, u) in ["user1.csv", "user2.csv"].into_iter().enumerate() {
        let rows = recorder::read_rows::<UserRow>(&dir.join(u), [true, false, false])
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        // The bench runs `run`'s default period.
        missed += crate::cli::check::DeadlineMisses::of(i + 1, &rows, PERIOD_S).missed_ticks;
        late_us.extend(rows.iter().map(|r| r.late_us));
    }
    Ok(Arm {
        late_us,
        missed,
        frames,
    })
}

/// Runs the group.
pub fn run(ctx: &Ctx) -> Result<Vec<Figure>> {
    let (pairs, seconds) = if ctx.quick { (1, 3) } else { (3, 10) };
    let root = std::env::temp_dir().join(format!("hapticnet-bench-live-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let (mut off, mut on) = (Vec::new(), Vec::new());
    let (mut m_off, mut m_on, mut frames) = (0u64, 0u64, 0u64);
    for p in 0..pairs {
        let a = one_run(&root.join(format!("off-{p}")), seconds, false)?;
        off.extend(a.late_us);
        m_off += a.missed;
        let b = one_run(&root.join(format!("on-{p}")), seconds, true)?;
        on.extend(b.late_us);
        m_on += b.missed;
        frames += b.frames;
    }
    let _ = std::fs::remove_dir_all(&root);
    for v in [&mut off, &mut on] {
        v.sort_by(|a, b| a.total_cmp(b));
    }
    let ticks = on.len();
    let what = "the same runs without --live (alternating)";
    let note = format!(
        "{pairs} pairs of {seconds} s real-time `run`s; both users' ticks: {ticks} with --live, {} without; \
         a TCP subscriber read {frames} SSE frames",
        off.len()
    );
    let (p99_on, p99_off) = (pct(&on, 0.99), pct(&off, 0.99));
    let (m_on, m_off) = (m_on as f64, m_off as f64);
    let out = vec![
        Figure::new(
            "live_late_p99_us",
            p99_on,
            Some(p99_off),
            "us",
            Better::Lower,
            what,
        )
        .target(
            "not disturbed: ratio <= 2 (or within 1 us)",
            Some(p99_on <= 2.0 * p99_off || p99_on - p99_off <= 1.0),
        )
        .note(note),
        Figure::new(
            "live_late_p999_us",
            pct(&on, 0.999),
            Some(pct(&off, 0.999)),
            "us",
            Better::Lower,
            what,
        ),
        Figure::new(
            "live_missed",
            m_on,
            Some(m_off),
            "ticks",
            Better::Lower,
            what,
        )
        .target(
            "not disturbed: ratio <= 2 (or within 3 ticks)",
            Some(m_on <= 2.0 * m_off || m_on - m_off <= 3.0),
        )
        .note("miss = a tick started more than T/2 late (`check`'s DeadlineMisses)"),
    ];
    Ok(out)
}
