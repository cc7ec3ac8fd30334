//! `run`'s exit codes beyond the check's: a safety stop, a peer timeout and a refused
//! config each get their own, so that scripts (and `sweep`) can tell them apart
//! (issue #16). The check's codes keep their meaning: 0 agree, 1 replay fails or
//! disagree, 3 undecided, 4 incomplete for any other reason (a truncated file, a
//! shutdown); 2 is an error and 5 a process that failed.

use sim::check::CheckStatus;

/// The run ended in a safety stop (either client's, or the server's relay of it).
pub const SAFETY_STOP: u8 = 6;
/// The run ended because a peer (the partner or the server) went silent.
pub const PEER_TIMEOUT: u8 = 7;
/// The config was refused: by `run` before anything started (the stability guard,
/// a session that cannot run), or by the server (a client's Reject).
pub const REFUSED: u8 = 8;

/// The client's exit code for "the server refused me" (`client::exit::REFUSED`).
pub const CLIENT_REFUSED: i32 = client::exit::REFUSED as i32;
/// The client's exit code for a safety stop (`client::exit::SAFETY_STOP`).
pub const CLIENT_SAFETY_STOP: i32 = client::exit::SAFETY_STOP as i32;
/// The client's exit code for a session that ended early: peer or server gone, peer
/// timeout (`client::exit::SESSION_ENDED`).
pub const CLIENT_SESSION_ENDED: i32 = client::exit::SESSION_ENDED as i32;

/// Whether a client's exit code is an outcome the check judges (a safety stop or a
/// session that ended early leave a recording), not a failed process.
pub fn client_exit_is_outcome(code: Option<i32>) -> bool {
    matches!(code, Some(0 | CLIENT_SAFETY_STOP | CLIENT_SESSION_ENDED))
}

/// `run`'s exit code for a checked run: the check's, except that an incomplete run
/// that a safety stop ended exits [`SAFETY_STOP`] and one that a peer timeout ended
/// exits [`PEER_TIMEOUT`]. `end_reason` is the server's (`session.json`),
/// `safety_flag` whether a user recorded a safety stop. A replay failure keeps its
/// code (1): it outranks how the run ended.
pub fn of_check(
    status: CheckStatus,
    check_code: u8,
    end_reason: Option<&str>,
    safety_flag: bool,
) -> u8 {
    if status != CheckStatus::Incomplete {
        return check_code;
    }
    if safety_flag || end_reason == Some("SafetyStop") {
        SAFETY_STOP
    } else if end_reason == Some("Timeout") {
        PEER_TIMEOUT
    } else {
        check_code
    }
}

/// The server's end reason recorded in a run directory, if any.
pub fn end_reason(dir: &std::path::Path) -> Option<String> {
    let t = std::fs::read_to_string(dir.join("session.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&t).ok()?;
    v["end_reason"].as_str().map(String::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incomplete_runs_say_how_they_ended() {
        let inc = CheckStatus::Incomplete;
        let code = inc.exit_code();
        assert_eq!(of_check(inc, code, Some("SafetyStop"), false), SAFETY_STOP);
        assert_eq!(of_check(inc, code, Some("Done"), true), SAFETY_STOP);
        assert_eq!(of_check(inc, code, Some("Timeout"), false), PEER_TIMEOUT);
        // Any other incomplete run keeps the check's code.
        assert_eq!(of_check(inc, code, Some("Shutdown"), false), code);
        assert_eq!(of_check(inc, code, None, false), code);
        // A complete run keeps the check's code whatever the end reason says.
        let ok = CheckStatus::Agree;
        assert_eq!(of_check(ok, 0, Some("Timeout"), false), 0);
        let rf = CheckStatus::ReplayFails;
        assert_eq!(of_check(rf, rf.exit_code(), Some("SafetyStop"), true), 1);
        // Distinct from each other and from every check code.
        let codes = [SAFETY_STOP, PEER_TIMEOUT, REFUSED];
        for c in codes {
            assert!(![0u8, 1, 2, 3, 4, 5].contains(&c));
        }
        assert!(codes[0] != codes[1] && codes[1] != codes[2] && codes[0] != codes[2]);
        assert!(client_exit_is_outcome(Some(CLIENT_SAFETY_STOP)));
        assert!(client_exit_is_outcome(Some(CLIENT_SESSION_ENDED)));
        assert!(!client_exit_is_outcome(Some(CLIENT_REFUSED)));
        assert!(!client_exit_is_outcome(Some(2)));
        assert!(!client_exit_is_outcome(None));
    }
}
