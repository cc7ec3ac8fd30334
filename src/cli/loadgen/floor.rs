//! The bare relay floor of `loadgen`: the least a server can do per datagram on this
//! machine. One thread on one UDP socket receives the users' uplinks with `recvmmsg`
//! and answers each with a Downlink-sized datagram carrying the uplink's header turned into
//! a Downlink (kind byte patched, no decoding, no VE, no recording) with `sendmmsg`,
//! to the sender. The same users, sender threads and receiver as the server
//! measurement drive it, so "server ns per datagram" and "floor ns per datagram"
//! come from the same run, the same sockets and the same load; their difference is
//! what the server's own work costs.

use anyhow::{bail, Result};
use std::net::{SocketAddr, UdpSocket};
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, Ordering};

/// Datagrams per `recvmmsg` / `sendmmsg` call.
const BATCH: usize = 64;
/// Length of a Downlink, bytes (the reply the floor sends).
const REPLY_LEN: usize = protocol::DOWNLINK_LEN;
/// Header byte holding the message kind, and the Downlink's code.
const KIND_BYTE: usize = 6;
const DOWNLINK: u8 = 0x11;
/// Header byte holding the sender; the server is 0.
const SENDER_BYTE: usize = 7;

/// A running floor relay: its address, and the thread that returns the CPU seconds
/// it used once `stop` is set.
pub(super) struct Floor {
    pub addr: SocketAddr,
    sock: UdpSocket,
}

impl Floor {
    /// Binds the relay's socket on loopback.
    pub fn bind() -> Result<Floor> {
        let sock = UdpSocket::bind("127.0.0.1:0")?;
        sock.set_read_timeout(Some(std::time::Duration::from_millis(5)))?;
        // The server's receive buffer (net_cmds), so both drop alike under a burst.
        socket2::SockRef::from(&sock).set_recv_buffer_size(4 << 20)?;
        Ok(Floor {
            addr: sock.local_addr()?,
            sock,
        })
    }

    /// Relays until `stop` is set; returns (thread CPU seconds, datagrams in + out).
    pub fn run(&self, stop: &AtomicBool) -> Result<(f64, u64)> {
        let fd = self.sock.as_raw_fd();
        let cpu0 = thread_cpu_s()?;
        let mut moved = 0u64;
        let mut bufs = vec![[0u8; 256]; BATCH];
        // SAFETY: sockaddr_storage and mmsghdr are plain old data; all-zero is valid.
        let mut names: Vec<libc::sockaddr_storage> =
            (0..BATCH).map(|_| unsafe { std::mem::zeroed() }).collect();
        let mut iov: Vec<libc::iovec> = bufs
            .iter_mut()
            .map(|b| libc::iovec {
                iov_base: b.as_mut_ptr().cast(),
                iov_len: b.len(),
            })
            .collect();
        let mut hdrs: Vec<libc::mmsghdr> = iov
            .iter_mut()
            .zip(names.iter_mut())
            .map(|(v, n)| {
                let mut h: libc::mmsghdr = unsafe { std::mem::zeroed() };
                h.msg_hdr.msg_iov = v;
                h.msg_hdr.msg_iovlen = 1;
                h.msg_hdr.msg_name = (n as *mut libc::sockaddr_storage).cast();
                h
            })
            .collect();
        while !stop.load(Ordering::Acquire) {
            // SAFETY: recvmmsg/sendmmsg on the socket this struct owns; every
            // pointer points into `bufs`, `names`, `iov` or `hdrs`, built once above
            // and never resized, so the addresses stay valid for every call.
            unsafe {
                for (h, v) in hdrs.iter_mut().zip(iov.iter_mut()) {
                    v.iov_len = 256;
                    h.msg_hdr.msg_namelen = std::mem::size_of::<libc::sockaddr_storage>() as u32;
                }
                // Blocks for the first datagram (up to the 5 ms read timeout), then
                // takes what else is queued.
                let got = libc::recvmmsg(
                    fd,
                    hdrs.as_mut_ptr(),
                    BATCH as u32,
                    libc::MSG_WAITFORONE,
                    std::ptr::null_mut(),
                );
                if got < 0 {
                    let e = std::io::Error::last_os_error();
                    match e.kind() {
                        std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted => continue,
                        _ => bail!("recvmmsg: {e}"),
                    }
                }
                let got = got as usize;
                for (b, v) in bufs.iter_mut().zip(iov.iter_mut()).take(got) {
                    b[KIND_BYTE] = DOWNLINK;
                    b[SENDER_BYTE] = 0;
                    v.iov_len = REPLY_LEN;
                }
                let sent = libc::sendmmsg(fd, hdrs.as_mut_ptr(), got as u32, 0);
                if sent < 0 {
                    bail!("sendmmsg: {}", std::io::Error::last_os_error());
                }
                moved += got as u64 + sent as u64;
            }
        }
        Ok((thread_cpu_s()? - cpu0, moved))
    }
}

/// CPU time of the calling thread (user + system), s.
fn thread_cpu_s() -> Result<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec into a live local.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        bail!("clock_gettime: {}", std::io::Error::last_os_error());
    }
    Ok(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

/// Sessions one core carries at `ns_per_datagram`: a session moves 4 datagrams per
/// 1 ms tick (2 uplinks in, 2 downlinks out), 4000 per second.
pub(super) fn sessions_per_core(ns_per_datagram: f64) -> f64 {
    if ns_per_datagram > 0.0 {
        1e9 / (4000.0 * ns_per_datagram)
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_session_is_4000_datagrams_per_second() {
        // 250 ns per datagram: one core does 4 M datagrams/s = 1000 sessions.
        assert!((sessions_per_core(250.0) - 1000.0).abs() < 1e-9);
        assert!((sessions_per_core(2500.0) - 100.0).abs() < 1e-9);
        assert!(sessions_per_core(0.0).is_infinite());
    }

    /// The floor answers an uplink header with a Downlink of the same tick, from
    /// the server, as long as a Downlink.
    #[test]
    fn the_floor_answers_each_datagram_with_a_downlink() {
        let f = Floor::bind().unwrap();
        let stop = AtomicBool::new(false);
        let c = UdpSocket::bind("127.0.0.1:0").unwrap();
        c.set_read_timeout(Some(std::time::Duration::from_secs(10)))
            .unwrap();
        let mut up = [0u8; protocol::UPLINK_LEN];
        up[..4].copy_from_slice(b"HNET");
        up[4..6].copy_from_slice(&protocol::PROTOCOL_VERSION.to_le_bytes());
        up[KIND_BYTE] = 0x10;
        up[SENDER_BYTE] = 1;
        up[16] = 42; // tick 42
        let (cpu, moved) = std::thread::scope(|s| {
            let h = s.spawn(|| f.run(&stop));
            c.send_to(&up, f.addr).unwrap();
            let mut b = [0u8; 256];
            let n = c.recv(&mut b).unwrap();
            stop.store(true, Ordering::Release);
            assert_eq!(n, REPLY_LEN);
            let (hd, kind) = protocol::decode_header(&b[..n]).unwrap();
            assert_eq!(kind, protocol::MessageKind::Downlink);
            assert_eq!(hd.tick, 42);
            assert_eq!(hd.sender, protocol::Sender::Server);
            h.join().unwrap().unwrap()
        });
        assert_eq!(moved, 2);
        assert!(cpu >= 0.0);
    }
}
