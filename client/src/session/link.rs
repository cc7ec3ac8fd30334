//! The datagram link to the server (UDP or QUIC) and sealing/opening of packets.

use super::*;

/// The socket the session talks through: a connected UDP socket or a QUIC
/// connection. Both carry the same datagrams.
pub(super) enum Link {
    Udp(UdpSocket),
    Quic(quinn::Connection),
}

/// A receive that failed: try again, or the link is gone for good.
pub(super) enum RecvError {
    Transient,
    Closed(String),
}

impl Link {
    /// Sends one datagram, best effort.
    pub(super) async fn send(&self, d: &[u8]) {
        match self {
            // ECONNREFUSED from a previous send shows up here on a connected socket.
            Link::Udp(s) => {
                let _ = s.send(d).await;
            }
            Link::Quic(c) => {
                let _ = c.send_datagram(bytes::Bytes::copy_from_slice(d));
            }
        }
    }

    /// Receives one datagram into `buf` (cancel safe).
    pub(super) async fn recv(&self, buf: &mut [u8]) -> Result<usize, RecvError> {
        match self {
            Link::Udp(s) => s.recv(buf).await.map_err(|_| RecvError::Transient),
            Link::Quic(c) => match c.read_datagram().await {
                Ok(d) if d.len() <= buf.len() => {
                    buf[..d.len()].copy_from_slice(&d);
                    Ok(d.len())
                }
                Ok(_) => Err(RecvError::Transient),
                Err(e) => Err(RecvError::Closed(e.to_string())),
            },
        }
    }
}

/// Encodes `p` into `tx` and, with a secret, seals it; the datagram's length.
pub(super) fn encode_sealed(link: &Option<AuthLink>, p: &Packet, tx: &mut [u8]) -> Option<usize> {
    let len = encode_into(p, tx).ok()?;
    match link {
        Some(l) => l.seal_up(tx, len),
        None => Some(len),
    }
}

/// Decodes a datagram from the server, verifying it first with a secret.
pub(super) fn receive(link: &mut Option<AuthLink>, d: &[u8]) -> Result<Packet, Refused> {
    match link {
        Some(l) => l.open(d),
        None => decode(d).map_err(|e| Refused::Dropped(e.name())),
    }
}
