//! NAT rebinding: user 1 reaches the server through a relay that, mid-run, switches
//! to a new upstream socket (a NAT giving the flow a new public port). The server
//! accepts the new address only because the packets carry valid tags and fresh
//! sequence numbers, rebinds the slot, and the lockstep session completes and replays
//! exactly.
//!
//! The opposite case: a copier sees every packet of user 1 and sends a copy from its
//! own address that reaches the server *before* the original (RFC 9000 §9.3.3,
//! off-path packet forwarding). The slot must not move: the session completes with
//! 0 rebinds. No timing assertions.
mod common;
use common::{bin, check_with_server_recording, spawn_server, stop_server, Proc};

use std::io::Read;
use std::net::{SocketAddr, UdpSocket};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

struct Nat {
    front: UdpSocket,
    up: Mutex<Arc<UdpSocket>>,
    client: Mutex<Option<SocketAddr>>,
    stop: AtomicBool,
}

/// Forwards what the server sends to `up` back to the client.
fn downstream(nat: Arc<Nat>, up: Arc<UdpSocket>) {
    std::thread::spawn(move || {
        let mut buf = [0u8; 2048];
        while !nat.stop.load(Ordering::Relaxed) {
            if let Ok(n) = up.recv(&mut buf) {
                if let Some(c) = *nat.client.lock().unwrap() {
                    let _ = nat.front.send_to(&buf[..n], c);
                }
            }
        }
    });
}

fn upstream_socket(server: SocketAddr) -> Arc<UdpSocket> {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.connect(server).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(50))).unwrap();
    Arc::new(s)
}

/// What the relay in front of user 1 does.
#[derive(Clone, Copy, PartialEq)]
enum Relay {
    /// After 600 packets, switch to a new upstream socket for good.
    Nat,
    /// After 600 packets, send a copy of each packet from another socket first.
    Copier,
}

#[test]
fn slot_rebinds_to_a_new_source_address_with_valid_tags() {
    let line = run_through(Relay::Nat, "nat");
    assert!(line.contains(" 1 rebinds"), "{line}");
}

#[test]
fn a_copy_that_overtakes_the_original_does_not_move_the_slot() {
    let line = run_through(Relay::Copier, "copier");
    assert!(line.contains(" 0 rebinds"), "{line}");
    assert!(line.contains("\"auth: replayed\""), "{line}");
}

/// Runs a lockstep session with user 1 behind `relay`; checks that both clients
/// finish and the replay holds; returns the server's stats line.
fn run_through(relay: Relay, tag: &str) -> String {
    let dir = std::env::temp_dir().join(format!("hapticnet-rebind-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let args = ["--secret", "nat", "--mode", "lockstep", "--duration", "2"];
    let (mut server, server_addr) = spawn_server(&dir.join("server"), &args);
    let front = UdpSocket::bind("127.0.0.1:0").unwrap();
    front
        .set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let nat = Arc::new(Nat {
        front,
        up: Mutex::new(upstream_socket(server_addr)),
        client: Mutex::new(None),
        stop: AtomicBool::new(false),
    });
    downstream(nat.clone(), nat.up.lock().unwrap().clone());
    let n2 = nat.clone();
    let copier = upstream_socket(server_addr);
    let forwarder = std::thread::spawn(move || {
        let mut buf = [0u8; 2048];
        let mut forwarded = 0u64;
        while !n2.stop.load(Ordering::Relaxed) {
            let Ok((n, from)) = n2.front.recv_from(&mut buf) else {
                continue;
            };
            *n2.client.lock().unwrap() = Some(from);
            forwarded += 1;
            if relay == Relay::Copier && forwarded > 600 {
                // The copy leaves first, from the copier's own address; it does not
                // forward what the server sends it.
                let _ = copier.send(&buf[..n]);
            }
            if relay == Relay::Nat && forwarded == 600 {
                // The NAT's mapping changes: a new public port from now on.
                let fresh = upstream_socket(server_addr);
                downstream(n2.clone(), fresh.clone());
                *n2.up.lock().unwrap() = fresh;
            }
            let _ = n2.up.lock().unwrap().send(&buf[..n]);
        }
    });
    let nat_addr = nat.front.local_addr().unwrap().to_string();
    let client = |u: &str, to: &str| {
        Proc(
            Command::new(bin())
                .args(["client", "--server", to, "--user", u, "--paced", "--out"])
                .arg(&dir)
                .env("HAPTICNET_SECRET", "nat")
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap(),
        )
    };
    let mut c1 = client("1", &nat_addr);
    let mut c2 = client("2", &server_addr.to_string());
    for (name, c) in [("client 1", &mut c1), ("client 2", &mut c2)] {
        let st = c.0.wait().unwrap();
        let mut err = String::new();
        c.0.stderr
            .as_mut()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        assert!(st.success(), "{name}: {err}");
    }
    nat.stop.store(true, Ordering::Relaxed);
    forwarder.join().unwrap();
    let stats = stop_server(&mut server);
    let line = stats.lines().find(|l| l.starts_with("server: ")).unwrap();
    println!("{line}");
    let text = check_with_server_recording(&dir, &dir.join("server"));
    assert!(text.contains("replay: holds"), "{text}");
    line.to_string()
}
