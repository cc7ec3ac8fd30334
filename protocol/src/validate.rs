//! Checking a decoded header against the session the receiver is in.

use crate::message::{Header, MessageKind, RejectReason, Sender};

/// What the receiver expects in headers: its session id and config hash.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Expect {
    /// The session id; a client that has not been welcomed yet uses 0.
    pub session_id: u64,
    /// The session's [`config_hash`](crate::config_hash).
    pub config_hash: u64,
}

/// Why a well-formed packet is refused by [`validate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    /// The packet belongs to another session.
    #[error("session id {got} != expected {expected}")]
    SessionMismatch {
        /// The receiver's session id.
        expected: u64,
        /// The packet's session id.
        got: u64,
    },
    /// The sender runs another configuration.
    #[error("config hash {got:#018x} != expected {expected:#018x}")]
    ConfigMismatch {
        /// The receiver's config hash.
        expected: u64,
        /// The packet's config hash.
        got: u64,
    },
    /// This kind of message may not come from this sender (e.g. an Uplink from the
    /// server, a Welcome from a client).
    #[error("{kind:?} may not be sent by {sender:?}")]
    UnexpectedSender {
        /// The message kind.
        kind: MessageKind,
        /// The header's sender.
        sender: Sender,
    },
}

impl Refusal {
    /// The reason code a server answers this refusal with.
    pub const fn reject_reason(&self) -> RejectReason {
        match self {
            Refusal::SessionMismatch { .. } => RejectReason::UnknownSession,
            Refusal::ConfigMismatch { .. } => RejectReason::ConfigMismatch,
            Refusal::UnexpectedSender { .. } => RejectReason::Malformed,
        }
    }

    /// A fixed name per variant, for counting refusals without unbounded keys.
    pub const fn name(&self) -> &'static str {
        match self {
            Refusal::SessionMismatch { .. } => "session mismatch",
            Refusal::ConfigMismatch { .. } => "config hash mismatch",
            Refusal::UnexpectedSender { .. } => "unexpected sender",
        }
    }
}

/// May `sender` send `kind`? Join and Uplink come from users; Welcome, Start, Reject,
/// Retry and Downlink from the server; Leave and Heartbeat from anyone.
pub const fn sender_allowed(kind: MessageKind, sender: Sender) -> bool {
    let from_server = matches!(sender, Sender::Server);
    match kind {
        MessageKind::Join | MessageKind::Uplink => !from_server,
        MessageKind::Welcome
        | MessageKind::Start
        | MessageKind::Reject
        | MessageKind::Retry
        | MessageKind::Downlink => from_server,
        MessageKind::Leave | MessageKind::Heartbeat => true,
    }
}

/// Checks a decoded header (from [`decode_header`](crate::decode_header) or
/// [`decode`](crate::decode)) against what the receiver expects.
///
/// Rules, in order:
/// 1. the sender must be allowed to send `kind` ([`sender_allowed`]);
/// 2. session id: must equal `expect.session_id`, except in a Join whose session id is 0
///    (the default session), and in a Welcome, Reject or Retry when `expect.session_id`
///    is 0 (a client not yet welcomed);
/// 3. config hash: must equal `expect.config_hash`, except in a Join whose hash is 0
///    (the client does not know the config yet), and in a Welcome, Reject or Retry,
///    which are not checked (a Welcome brings the config, and its hash is checked
///    against it by [`decode`](crate::decode); a Reject is itself the refusal; a Retry
///    answers a Join before any config is known).
pub fn validate(header: &Header, kind: MessageKind, expect: &Expect) -> Result<(), Refusal> {
    if !sender_allowed(kind, header.sender) {
        return Err(Refusal::UnexpectedSender {
            kind,
            sender: header.sender,
        });
    }
    let from_server_to_newcomer = matches!(
        kind,
        MessageKind::Welcome | MessageKind::Reject | MessageKind::Retry
    );
    let session_ok = header.session_id == expect.session_id
        || (kind == MessageKind::Join && header.session_id == 0)
        || (from_server_to_newcomer && expect.session_id == 0);
    if !session_ok {
        return Err(Refusal::SessionMismatch {
            expected: expect.session_id,
            got: header.session_id,
        });
    }
    let config_ok = header.config_hash == expect.config_hash
        || (kind == MessageKind::Join && header.config_hash == 0)
        || from_server_to_newcomer;
    if !config_ok {
        return Err(Refusal::ConfigMismatch {
            expected: expect.config_hash,
            got: header.config_hash,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXPECT: Expect = Expect {
        session_id: 9,
        config_hash: 0xabcd,
    };

    fn header(sender: Sender, session_id: u64, config_hash: u64) -> Header {
        Header {
            sender,
            session_id,
            tick: 0,
            seq: 0,
            config_hash,
        }
    }

    #[test]
    fn matching_headers_pass() {
        for kind in MessageKind::ALL {
            let sender = if sender_allowed(kind, Sender::User2) {
                Sender::User2
            } else {
                Sender::Server
            };
            assert_eq!(validate(&header(sender, 9, 0xabcd), kind, &EXPECT), Ok(()));
        }
    }

    #[test]
    fn mismatches_are_refused_with_a_reason() {
        let r = validate(
            &header(Sender::User1, 8, 0xabcd),
            MessageKind::Uplink,
            &EXPECT,
        );
        assert_eq!(
            r,
            Err(Refusal::SessionMismatch {
                expected: 9,
                got: 8
            })
        );
        assert_eq!(r.unwrap_err().reject_reason(), RejectReason::UnknownSession);
        let r = validate(
            &header(Sender::User1, 9, 0xabce),
            MessageKind::Heartbeat,
            &EXPECT,
        );
        assert_eq!(
            r,
            Err(Refusal::ConfigMismatch {
                expected: 0xabcd,
                got: 0xabce
            })
        );
        assert_eq!(r.unwrap_err().reject_reason(), RejectReason::ConfigMismatch);
        let r = validate(
            &header(Sender::Server, 9, 0xabcd),
            MessageKind::Uplink,
            &EXPECT,
        );
        assert!(matches!(r, Err(Refusal::UnexpectedSender { .. })));
        let r = validate(
            &header(Sender::User1, 9, 0xabcd),
            MessageKind::Downlink,
            &EXPECT,
        );
        assert!(matches!(r, Err(Refusal::UnexpectedSender { .. })));
    }

    #[test]
    fn join_wildcards() {
        let h = header(Sender::User1, 0, 0);
        assert_eq!(validate(&h, MessageKind::Join, &EXPECT), Ok(()));
        let h = header(Sender::User1, 0, 0x1234);
        assert!(matches!(
            validate(&h, MessageKind::Join, &EXPECT),
            Err(Refusal::ConfigMismatch { .. })
        ));
        // Zero is not a wildcard outside Join.
        let h = header(Sender::User1, 0, 0);
        assert!(validate(&h, MessageKind::Uplink, &EXPECT).is_err());
    }

    #[test]
    fn newcomer_accepts_welcome_and_reject() {
        let fresh = Expect {
            session_id: 0,
            config_hash: 0,
        };
        for kind in [MessageKind::Welcome, MessageKind::Reject] {
            assert_eq!(
                validate(&header(Sender::Server, 77, 0x99), kind, &fresh),
                Ok(())
            );
        }
        assert!(validate(
            &header(Sender::Server, 77, 0x99),
            MessageKind::Start,
            &fresh
        )
        .is_err());
    }
}
