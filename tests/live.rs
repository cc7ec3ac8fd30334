//! `run --live`: the event stream read over plain TCP (no browser) carries every
//! user row's statistics, the decimated C and X, the prediction and the realized
//! rate; the page counts frames in headless Chromium; a non-loopback address is
//! refused.

mod common;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("hapticnet-live-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Starts `run --live 127.0.0.1:0` and returns it with the address it printed and
/// the rest of its stdout.
// The child is returned to the caller, which waits for it; after a panic here the
// run still ends by itself after its bounded --duration.
#[allow(clippy::zombie_processes)]
fn start_run(
    dir: &std::path::Path,
    seconds: &str,
) -> (Child, String, BufReader<std::process::ChildStdout>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hapticnet"))
        .args([
            "run",
            "--live",
            "127.0.0.1:0",
            "--duration",
            seconds,
            "--out",
        ])
        .arg(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    loop {
        line.clear();
        if out.read_line(&mut line).unwrap() == 0 {
            let status = child.wait();
            panic!("run ended ({status:?}) before printing live:");
        }
        if let Some(rest) = line.trim().strip_prefix("live: http://") {
            let addr = rest.trim_end_matches('/').to_string();
            return (child, addr, out);
        }
    }
}

#[test]
fn the_event_stream_over_tcp_carries_the_whole_run() {
    let dir = scratch("sse");
    let (mut child, addr, mut out) = start_run(&dir, "2");
    let mut s = TcpStream::connect(&addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    // HTTP/1.0: the body is the raw event stream, not chunked.
    s.write_all(b"GET /events HTTP/1.0\r\nAccept: text/event-stream\r\n\r\n")
        .unwrap();
    let mut r = BufReader::new(s);
    let mut head = String::new();
    let mut line = String::new();
    while r.read_line(&mut line).unwrap() > 2 {
        head.push_str(&line);
        line.clear();
    }
    assert!(
        head.starts_with("HTTP/1.0 200") || head.starts_with("HTTP/1.1 200"),
        "{head}"
    );
    assert!(
        head.to_ascii_lowercase()
            .contains("content-type: text/event-stream"),
        "{head}"
    );
    let started = Instant::now();
    let mut frames: Vec<serde_json::Value> = Vec::new();
    loop {
        line.clear();
        if r.read_line(&mut line).unwrap() == 0 {
            break; // the server closed the stream after the last frame
        }
        if let Some(d) = line.trim_end().strip_prefix("data: ") {
            let v: serde_json::Value = serde_json::from_str(d).unwrap();
            let done = v["done"].as_bool().unwrap();
            frames.push(v);
            if done {
                break;
            }
        }
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no last frame"
        );
    }
    let mut rest = String::new();
    out.read_to_string(&mut rest).unwrap();
    child.wait().unwrap();

    let last = frames.last().expect("frames");
    assert_eq!(last["done"], true);
    // Frame numbers only grow; with none dropped, the points are every 33rd tick.
    let ns: Vec<u64> = frames.iter().map(|f| f["n"].as_u64().unwrap()).collect();
    assert!(ns.windows(2).all(|w| w[0] < w[1]), "{ns:?}");
    assert!(frames.len() >= 10, "{} frames", frames.len());
    for user in 0..2 {
        // The rows the recorder wrote (a loaded machine can end a run early).
        let csv = std::fs::read_to_string(dir.join(format!("user{}.csv", user + 1))).unwrap();
        let recorded: Vec<u64> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        let n = recorded.len() as u64;
        let stats = &last["stats"][user];
        assert_eq!(
            stats["rows"],
            n,
            "user {}: every recorded row counted",
            user + 1
        );
        let lat: u64 = stats["lateness_counts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap())
            .sum();
        assert_eq!(lat, n);
        let delays: u64 = stats["delay_counts"]
            .as_object()
            .unwrap()
            .values()
            .map(|c| c.as_u64().unwrap())
            .sum();
        assert_eq!(delays, n);
        let ticks: Vec<u64> = frames
            .iter()
            .flat_map(|f| f["points"][user]["tick"].as_array().unwrap().clone())
            .map(|t| t.as_u64().unwrap())
            .collect();
        assert!(
            ticks.iter().all(|t| t.is_multiple_of(33)),
            "decimated to every 33rd tick"
        );
        assert!(ticks.windows(2).all(|w| w[0] < w[1]));
        if ns.windows(2).all(|w| w[1] == w[0] + 1) && ns[0] == 1 {
            let expected: Vec<u64> = recorded
                .into_iter()
                .filter(|t| t.is_multiple_of(33))
                .collect();
            assert_eq!(ticks, expected);
        }
    }
    // The rates the run printed.
    let pred = last["predicted_rho"].as_f64().unwrap();
    let printed = rest
        .lines()
        .find(|l| l.starts_with("rates"))
        .and_then(|l| l.split("predicted ").nth(1))
        .and_then(|s| s.split('/').next())
        .expect("a rates line");
    assert_eq!(format!("{pred:.8}"), printed, "{rest}");
    if let Some(realized) = last["realized_rho"].as_f64() {
        assert!(rest.contains(&format!("realized {realized:.8}")), "{rest}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_non_loopback_address_is_refused() {
    let dir = scratch("refused");
    let out = Command::new(env!("CARGO_BIN_EXE_hapticnet"))
        .args(["run", "--live", "0.0.0.0:0", "--duration", "0.1", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("loopback only"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The page in headless Chromium counts the frames it received into the DOM.
/// Without Chromium the test says so on stdout, and fails when CI is set.
#[test]
fn the_page_counts_frames_in_headless_chromium() {
    let Some(chromium) = common::chromium_or_skip("the_page_counts_frames_in_headless_chromium")
    else {
        return;
    };
    let dir = scratch("chromium");
    // Long enough for Chromium to start and watch 4 s on a loaded 2-core machine; the
    // page gets the frames so far first, whenever it connects.
    let (mut child, addr, mut run_out) = start_run(&dir, "12");
    let profile = scratch("chromium-profile");
    let out = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--virtual-time-budget=3000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(format!("http://{addr}/"))
        .output()
        .unwrap();
    let mut run_text = String::new();
    run_out.read_to_string(&mut run_text).unwrap();
    let status = child.wait().unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    let count: u64 = dom
        .split("<span id=\"updates\">")
        .nth(1)
        .and_then(|s| s.split('<').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            panic!(
                "no counter in the DOM: {}\nrun ({status}): {run_text}\nchromium stderr: {}",
                &dom[..dom.len().min(500)],
                String::from_utf8_lossy(&out.stderr)
            )
        });
    println!("chromium: the page counted {count} frames");
    assert!(count >= 5, "the page counted {count} frames");
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(&profile).ok();
}
