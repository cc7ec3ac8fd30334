//! The exit codes of `hapticnet client`, in one place (README "Other commands",
//! `docs/security.md` "Exit codes"). `hapticnet run` and `sweep` read them back from
//! their children.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | the run reached its last tick |
//! | 2 | an error: bad arguments, a socket, a recording, no answer to the Join |
//! | 3 | the session ended early: the peer or the server is gone (peer timeout, a silent server, its Shutdown), also before the run started (its join timeout) |
//! | 4 | a safety stop: this client's (force clamp, velocity limit, passivity observer) or the partner's, which the server relays |
//! | 5 | refused: the server rejected the Join (wrong secret, slot taken, config or version mismatch, session limit) or its config cannot run here |

use crate::session::{ClientError, ClientReport, EndKind};

/// The run reached its last tick.
pub const OK: u8 = 0;
/// Any other error (bad arguments, I/O, no answer from the server).
pub const ERROR: u8 = 2;
/// The session ended early: peer or server gone (peer timeout), server shutdown,
/// or the session expired before it started.
pub const SESSION_ENDED: u8 = 3;
/// The run was stopped for safety (this client's or its partner's stop).
pub const SAFETY_STOP: u8 = 4;
/// The server refused the Join, or the session's config cannot run on this client.
pub const REFUSED: u8 = 5;

/// The exit code of a finished run.
pub fn of_report(r: &ClientReport) -> u8 {
    match r.end_kind {
        EndKind::Done => OK,
        EndKind::SafetyStop => SAFETY_STOP,
        EndKind::EndedEarly => SESSION_ENDED,
    }
}

/// The exit code of a client that stopped with an error.
pub fn of_error(e: &ClientError) -> u8 {
    match e {
        ClientError::Refused(..) | ClientError::Config(_) => REFUSED,
        ClientError::EndedBeforeStart(..) | ClientError::ServerSilent(..) => SESSION_ENDED,
        ClientError::Io(_)
        | ClientError::NoAnswer(..)
        | ClientError::Record(_)
        | ClientError::Quic(_)
        | ClientError::Internal(_) => ERROR,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_outcome_has_its_own_code() {
        let codes = [OK, ERROR, SESSION_ENDED, SAFETY_STOP, REFUSED];
        for (i, a) in codes.iter().enumerate() {
            for b in &codes[i + 1..] {
                assert_ne!(a, b);
            }
        }
        let refused = ClientError::Refused(protocol::RejectReason::SlotTaken, "x".into());
        assert_eq!(of_error(&refused), REFUSED);
        assert_eq!(of_error(&ClientError::Config("tf".into())), REFUSED);
        let ended = ClientError::EndedBeforeStart(protocol::LeaveReason::Timeout, "x".into());
        assert_eq!(of_error(&ended), SESSION_ENDED);
        let silent = ClientError::ServerSilent(std::time::Duration::from_secs(1), 5);
        assert_eq!(of_error(&silent), SESSION_ENDED);
        let none = ClientError::NoAnswer("127.0.0.1:1".parse().unwrap(), Default::default());
        assert_eq!(of_error(&none), ERROR);
        assert_eq!(of_error(&ClientError::Internal("x".into())), ERROR);
    }
}
