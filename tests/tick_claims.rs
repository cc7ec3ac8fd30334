//! Issue #13, "Tick claims", against the real server: one real-time Uplink that
//! claims the last tick of a 60 s session (the fast-forward attack) is refused and
//! counted; the server sends nothing back for it. The bytes the attacker's two
//! sockets receive are printed (HNET_SERVER_BIN measures another build: the old one
//! ran all 60 000 VE ticks at once and sent megabytes back). No timing assertions:
//! the receive window is a measurement window.
mod common;
use common::{stop_server, tmp};

use protocol::{
    decode, encode_into, Header, Join, Message, Packet, Sender, SlotRequest, SoftwareVersion,
    Uplink,
};
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

fn send(s: &UdpSocket, to: SocketAddr, p: &Packet) -> usize {
    let mut b = vec![0u8; protocol::MAX_PACKET_LEN];
    let n = encode_into(p, &mut b).unwrap();
    s.send_to(&b[..n], to).unwrap();
    n
}

fn header(sender: Sender, tick: u64, seq: u64, hash: u64) -> Header {
    Header {
        sender,
        session_id: 1,
        tick,
        seq,
        config_hash: hash,
    }
}

/// (bytes, highest downlink tick) received on `s` until 500 ms pass with nothing.
fn drain(s: &UdpSocket) -> (usize, Option<u64>) {
    s.set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    let (mut bytes, mut top) = (0, None);
    let mut buf = [0u8; 2048];
    let guard = Instant::now() + Duration::from_secs(30);
    while let Ok(n) = s.recv(&mut buf) {
        bytes += n;
        if let Ok(p) = decode(&buf[..n]) {
            if matches!(p.message, Message::Downlink(_)) {
                top = top.max(Some(p.header.tick));
            }
        }
        if Instant::now() > guard {
            break;
        }
    }
    (bytes, top)
}

#[test]
fn one_uplink_claiming_the_last_tick_is_refused_not_run() {
    let out = tmp("tick-claims");
    let args = [
        "--mode",
        "realtime",
        "--duration",
        "60",
        "--peer-timeout-ms",
        "10000",
    ];
    let (mut server, addr) = match std::env::var("HNET_SERVER_BIN") {
        Ok(b) => {
            let mut c = common::Proc(
                std::process::Command::new(b)
                    .args(["server", "--listen", "127.0.0.1:0", "--out"])
                    .arg(&out)
                    .args(args)
                    .stdout(std::process::Stdio::piped())
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap(),
            );
            let a = common::listening_addr(&mut c.0);
            (c, a)
        }
        Err(_) => common::spawn_server(&out, &args),
    };
    let users = [
        UdpSocket::bind("127.0.0.1:0").unwrap(),
        UdpSocket::bind("127.0.0.1:0").unwrap(),
    ];
    let mut hash = 0;
    for (i, s) in users.iter().enumerate() {
        let slot = if i == 0 {
            SlotRequest::One
        } else {
            SlotRequest::Two
        };
        let cookie = common::cookie_for(s, addr, 0);
        let join = Packet::new(
            header(Sender::User1, 0, 0, 0),
            Message::Join(Join {
                requested_slot: slot,
                token: cookie.to_vec(),
                client_version: SoftwareVersion::CURRENT,
                device: protocol::DeviceCaps::phantom(),
            }),
        );
        send(s, addr, &join);
        s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
        let mut buf = [0u8; 2048];
        let n = s.recv(&mut buf).unwrap();
        let Message::Welcome(w) = decode(&buf[..n]).unwrap().message else {
            panic!("no Welcome")
        };
        hash = protocol::config_hash(&w.config);
    }
    // Both are in: Start went out; drain it.
    for s in &users {
        drain(s);
    }
    let sent = send(
        &users[0],
        addr,
        &Packet::new(
            header(Sender::User1, 59_999, 1, hash),
            Message::Uplink(Uplink::default()),
        ),
    );
    let (b1, top1) = drain(&users[0]);
    let (b2, top2) = drain(&users[1]);
    println!(
        "fast-forward: {sent} B sent, {} B received back ({b1} + {b2}), highest downlink tick {:?}",
        b1 + b2,
        top1.max(top2)
    );
    let err = stop_server(&mut server);
    assert!(
        top1.max(top2).is_none_or(|t| t < 1000),
        "the server ran ahead to tick {:?}",
        top1.max(top2)
    );
    assert!(err.contains("\"uplink tick out of window\": 1"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}
