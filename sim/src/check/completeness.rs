//! Completeness rule: a run is complete only when every recorded file holds every
//! planned tick, in order, and the server says the session ended because it reached
//! its planned length.
//!
//! Inputs are plain values read by the shell (tick columns, the manifest's planned
//! length, the `end_reason` string of the server's `session.json`). The end reason is
//! read generically: `"Done"` counts as complete; any other string, including one
//! this version does not know, is an incomplete run with that reason — with one
//! exception, written here because it is a reading, not a rule of the thesis: a
//! `Timeout` or `Shutdown` *after* the server ran every planned VE tick (its
//! `ve_ticks` ≥ the planned length) is the teardown of a finished run whose last
//! `Leave(Done)` datagram was lost (lockstep keeps the session open for
//! retransmissions until both users have left), not a run cut short; every file must
//! still hold every planned tick.

use serde::{Deserialize, Serialize};

/// The server end reason of a session that reached its planned length.
pub const END_REASON_DONE: &str = "Done";

/// One recorded file's tick column.
#[derive(Debug, Clone, Copy)]
pub struct FileTicks<'a> {
    /// File name for messages (`user1.csv`).
    pub name: &'a str,
    /// The `tick` column, row by row.
    pub ticks: &'a [u64],
}

/// What the server said about the end of the session (`session.json`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ServerEnd {
    /// `end_reason` (`Done`, `Timeout`, `SafetyStop`, `Shutdown`, …).
    pub reason: String,
    /// `end_text`: the server's detail.
    pub text: String,
    /// `ve_ticks`: VE ticks the server had run when the session ended.
    pub ve_ticks: Option<u64>,
}

/// Inputs of [`assess`].
#[derive(Debug, Clone)]
pub struct CompletenessInput<'a> {
    /// Planned ticks (manifest `duration_ticks`); None when the manifest lacks it.
    pub planned_ticks: Option<u64>,
    /// Every recorded file (both users and the server).
    pub files: Vec<FileTicks<'a>>,
    /// The server's end of the session; None when `session.json` is missing.
    pub server_end: Option<ServerEnd>,
    /// First tick a user recorded a safety stop at (`FLAG_SAFETY_STOP`), if any.
    pub safety_stop_tick: Option<u64>,
}

/// The completeness verdict with every reason found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Completeness {
    /// True only when no reason below applies.
    pub complete: bool,
    /// Planned ticks.
    pub planned_ticks: Option<u64>,
    /// Ticks recorded in order from 0, per file (`name: ticks`).
    pub recorded_ticks: Vec<(String, u64)>,
    /// Why the run is incomplete (empty when complete), most important first.
    pub reasons: Vec<String>,
}

impl Completeness {
    /// The reasons as one line ("complete" when there are none).
    pub fn reason_line(&self) -> String {
        if self.complete {
            "complete".to_string()
        } else {
            format!("INCOMPLETE: {}", self.reasons.join("; "))
        }
    }
}

/// Ticks recorded in order from 0: the length of the prefix whose row `i` has
/// tick `i` (a gap, a repeat or a reordering ends it).
pub fn ticks_in_order(ticks: &[u64]) -> u64 {
    ticks
        .iter()
        .enumerate()
        .take_while(|(i, &t)| t == *i as u64)
        .count() as u64
}

/// Applies the rule of the module docs.
pub fn assess(inp: &CompletenessInput<'_>) -> Completeness {
    let mut reasons = Vec::new();
    if let Some(t) = inp.safety_stop_tick {
        reasons.push(format!("a safety stop at tick {t}"));
    }
    match &inp.server_end {
        None => reasons.push(
            "no session.json: how the server's session ended is unknown (server gone?)".to_string(),
        ),
        Some(e) if e.reason == END_REASON_DONE => {}
        Some(e)
            if matches!(e.reason.as_str(), "Timeout" | "Shutdown")
                && matches!((e.ve_ticks, inp.planned_ticks), (Some(v), Some(p)) if v >= p) => {}
        Some(e) => {
            let what = match e.reason.as_str() {
                "Timeout" => "a peer timeout",
                "Shutdown" => "the server shut down",
                "SafetyStop" => "a safety stop",
                "" => "the server recorded no end",
                _ => "an early end",
            };
            reasons.push(format!(
                "the server ended the session with {what} ({}{}{})",
                e.reason,
                if e.text.is_empty() { "" } else { ": " },
                e.text
            ));
        }
    }
    let mut recorded = Vec::new();
    for f in &inp.files {
        let ok = ticks_in_order(f.ticks);
        recorded.push((f.name.to_string(), ok));
        if f.ticks.is_empty() {
            reasons.push(format!("{}: empty (no rows)", f.name));
            continue;
        }
        if ok < f.ticks.len() as u64 {
            reasons.push(format!(
                "{}: row {} has tick {} (ticks out of order or missing)",
                f.name, ok, f.ticks[ok as usize]
            ));
        }
        match inp.planned_ticks {
            Some(p) if ok < p => {
                reasons.push(format!("{}: truncated, {ok} of {p} ticks", f.name));
            }
            Some(p) if f.ticks.len() as u64 > p => {
                reasons.push(format!(
                    "{}: {} rows, more than the {p} planned",
                    f.name,
                    f.ticks.len()
                ));
            }
            _ => {}
        }
    }
    if inp.planned_ticks.is_none() {
        reasons.push("manifest.json has no duration_ticks: the planned length is unknown".into());
    }
    Completeness {
        complete: reasons.is_empty(),
        planned_ticks: inp.planned_ticks,
        recorded_ticks: recorded,
        reasons,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn done() -> Option<ServerEnd> {
        Some(ServerEnd {
            reason: "Done".into(),
            text: String::new(),
            ve_ticks: Some(100),
        })
    }

    fn input<'a>(planned: u64, f: [&'a [u64]; 3], end: Option<ServerEnd>) -> CompletenessInput<'a> {
        CompletenessInput {
            planned_ticks: Some(planned),
            files: vec![
                FileTicks {
                    name: "user1.csv",
                    ticks: f[0],
                },
                FileTicks {
                    name: "user2.csv",
                    ticks: f[1],
                },
                FileTicks {
                    name: "server.csv",
                    ticks: f[2],
                },
            ],
            server_end: end,
            safety_stop_tick: None,
        }
    }

    #[test]
    fn all_ticks_and_done_is_complete() {
        let t: Vec<u64> = (0..100).collect();
        let c = assess(&input(100, [&t, &t, &t], done()));
        assert!(c.complete, "{c:?}");
        assert_eq!(c.reason_line(), "complete");
    }

    #[test]
    fn a_truncated_or_empty_file_is_incomplete() {
        let t: Vec<u64> = (0..100).collect();
        let c = assess(&input(100, [&t, &t[..10], &t], done()));
        assert!(!c.complete);
        assert!(
            c.reasons[0].contains("user2.csv: truncated, 10 of 100"),
            "{c:?}"
        );
        let c = assess(&input(100, [&t, &t, &[]], done()));
        assert!(!c.complete);
        assert!(c.reasons[0].contains("server.csv: empty"), "{c:?}");
    }

    #[test]
    fn a_gap_a_repeat_or_extra_rows_are_incomplete() {
        let t: Vec<u64> = (0..100).collect();
        let mut g = t.clone();
        g[50] = 51;
        let c = assess(&input(100, [&t, &g, &t], done()));
        assert!(!c.complete);
        assert!(c.reasons.iter().any(|r| r.contains("row 50 has tick 51")));
        let long: Vec<u64> = (0..101).collect();
        assert!(!assess(&input(100, [&t, &t, &long], done())).complete);
    }

    #[test]
    fn any_end_reason_but_done_is_incomplete_even_an_unknown_one() {
        let t: Vec<u64> = (0..100).collect();
        for (reason, says) in [
            ("Timeout", "a peer timeout"),
            ("SafetyStop", "a safety stop"),
            ("Shutdown", "the server shut down"),
            ("SomethingNew", "an early end (SomethingNew: why)"),
        ] {
            let end = Some(ServerEnd {
                reason: reason.into(),
                text: "why".into(),
                ve_ticks: Some(99),
            });
            let c = assess(&input(100, [&t, &t, &t], end));
            assert!(!c.complete, "{reason}");
            assert!(c.reasons[0].contains(says), "{c:?}");
        }
        let c = assess(&input(100, [&t, &t, &t], None));
        assert!(!c.complete);
        assert!(c.reasons[0].contains("no session.json"));
    }

    /// A timeout or shutdown after every VE tick ran (a lost final Leave) is the
    /// teardown of a finished run; one tick short, or another reason, is not.
    #[test]
    fn teardown_after_the_last_ve_tick_is_complete() {
        let t: Vec<u64> = (0..100).collect();
        let end = |reason: &str, ve: u64| {
            Some(ServerEnd {
                reason: reason.into(),
                text: String::new(),
                ve_ticks: Some(ve),
            })
        };
        assert!(assess(&input(100, [&t, &t, &t], end("Shutdown", 100))).complete);
        assert!(assess(&input(100, [&t, &t, &t], end("Timeout", 100))).complete);
        assert!(!assess(&input(100, [&t, &t, &t], end("Timeout", 99))).complete);
        assert!(!assess(&input(100, [&t, &t, &t], end("SafetyStop", 100))).complete);
        assert!(!assess(&input(100, [&t, &t, &t], end("NewReason", 100))).complete);
    }

    #[test]
    fn a_safety_stop_flag_or_unknown_plan_is_incomplete() {
        let t: Vec<u64> = (0..100).collect();
        let mut i = input(100, [&t, &t, &t], done());
        i.safety_stop_tick = Some(87);
        let c = assess(&i);
        assert!(!c.complete);
        assert_eq!(c.reasons[0], "a safety stop at tick 87");
        let mut i = input(100, [&t, &t, &t], done());
        i.planned_ticks = None;
        assert!(!assess(&i).complete);
    }
}
