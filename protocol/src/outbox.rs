//! Numbering outgoing packets: one sender's header fields and its sequence counter.

use crate::message::{Header, Message, Packet, Sender};

/// Builds one sender's packets: fixed sender, session and config hash, and a `seq`
/// that goes up by one per packet (what the receiver's replay window expects).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Outbox {
    /// Who sends.
    pub sender: Sender,
    /// The session.
    pub session_id: u64,
    /// The session's config hash.
    pub config_hash: u64,
    /// The `seq` the next packet gets.
    pub next_seq: u64,
}

impl Outbox {
    /// The packet carrying `m` at `tick`, with the next sequence number.
    pub fn packet(&mut self, tick: u64, m: Message) -> Packet {
        let seq = self.next_seq;
        self.next_seq += 1;
        Packet::new(
            Header {
                sender: self.sender,
                session_id: self.session_id,
                tick,
                seq,
                config_hash: self.config_hash,
            },
            m,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_consecutively() {
        let mut o = Outbox {
            sender: Sender::User2,
            session_id: 7,
            config_hash: 9,
            next_seq: 5,
        };
        let a = o.packet(1, Message::Heartbeat);
        let b = o.packet(2, Message::Heartbeat);
        assert_eq!((a.header.seq, b.header.seq), (5, 6));
        assert_eq!(
            (b.header.tick, b.header.session_id, b.header.config_hash),
            (2, 7, 9)
        );
        assert_eq!(b.header.sender, Sender::User2);
    }
}
