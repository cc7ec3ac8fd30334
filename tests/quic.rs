//! `--transport quic` end to end: the real binary, a server and two clients on
//! 127.0.0.1:0, the datagrams carried as QUIC DATAGRAM frames over TLS 1.3.
//! No timing assertions: lockstep runs are compared tick by tick.

mod common;
use common::{bin, column, run_ok, tmp};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn lockstep_thesis_over_quic_equals_udp_bit_for_bit() {
    let q = tmp("quic-thesis");
    let text = run_ok(
        &[
            "run",
            "--preset",
            "thesis",
            "--duration",
            "3",
            "--transport",
            "quic",
        ],
        &q,
    );
    assert!(text.contains("replay: holds"), "{text}");
    assert!(text.contains("(quic)"), "{text}");
    let u = tmp("udp-thesis");
    let text = run_ok(&["run", "--preset", "thesis", "--duration", "3"], &u);
    assert!(text.contains("replay: holds"), "{text}");
    for user in ["user1.csv", "user2.csv"] {
        let a = column(&q.join(user), "C_x");
        let b = column(&u.join(user), "C_x");
        assert_eq!(a.len(), 300, "{user}");
        assert_eq!(a.len(), b.len(), "{user}");
        for (n, (x, y)) in a.iter().zip(&b).enumerate() {
            assert_eq!(x.to_bits(), y.to_bits(), "{user} tick {n}: {x} vs {y}");
        }
    }
}

#[test]
fn realtime_run_over_quic_replays() {
    let q = tmp("quic-realtime");
    let text = run_ok(&["run", "--duration", "1", "--transport", "quic"], &q);
    assert!(text.contains("replay: holds"), "{text}");
    assert_eq!(column(&q.join("user1.csv"), "C_x").len(), 1000);
}

/// Kills the server when dropped.
struct Child(std::process::Child);
impl Drop for Child {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn client_with_a_wrong_pin_is_refused() {
    let dir = tmp("quic-pin");
    let mut srv = Child(
        Command::new(bin())
            .args([
                "server",
                "--transport",
                "quic",
                "--listen",
                "127.0.0.1:0",
                "--mode",
                "lockstep",
            ])
            .arg("--out")
            .arg(dir.join("server"))
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut lines = BufReader::new(srv.0.stdout.take().unwrap()).lines();
    let addr = lines.next().unwrap().unwrap();
    let addr = addr.strip_prefix("listening ").unwrap().to_string();
    let fp = lines.next().unwrap().unwrap();
    let fp = fp.strip_prefix("cert-sha256 ").unwrap().to_string();
    assert_eq!(fp.len(), 64, "{fp}");
    // The right pin with the last digit changed.
    let last = if fp.ends_with('0') { "1" } else { "0" };
    let wrong = format!("{}{last}", &fp[..63]);
    let t0 = Instant::now();
    let mut c = Command::new(bin())
        .args(["client", "--server", &addr, "--transport", "quic"])
        .arg(format!("--server-cert-sha256={wrong}"))
        .args(["--join-timeout", "5", "--out"])
        .arg(dir.join("client"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Bounded: the client must give up on its own (the join timeout at most);
    // killed here if it hangs far beyond that.
    let status = loop {
        if let Some(s) = c.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = c.kill();
            panic!("client with a wrong pin did not exit");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut c.stderr.take().unwrap(), &mut err).unwrap();
    assert!(!status.success(), "{err}");
    assert!(err.contains("does not match the pin"), "{err}");
    assert!(err.contains(&fp), "names the presented certificate: {err}");
    // And no recording was started by the refused client.
    assert!(!dir.join("client").join("user1.csv").exists());
    // A client without any pin is told what to pass.
    let out = Command::new(bin())
        .args(["client", "--server", &addr, "--transport", "quic", "--out"])
        .arg(dir.join("client"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--server-cert-sha256"), "{err}");
}
