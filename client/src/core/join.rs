//! The join handshake as a sans-IO state machine: when to send the Join (again),
//! the server's address cookie (Retry), Welcome and Start in either order, a Reject,
//! an unauthenticated Reject kept as advice, the Leave of a session that ended before
//! it started, and the join timeout. Every call takes `now_us` (µs on any monotonic
//! clock the caller picks); the shell (`session::network`) encodes, sends, receives
//! and reads the clock.

use protocol::cookie::Cookie;
use protocol::{LeaveReason, Message, Packet, Reject, RejectReason, Sender, SessionConfig, Slot};

/// What the handshake learned once it is done.
#[derive(Debug, Clone, PartialEq)]
pub struct Joined {
    /// The slot the server assigned.
    pub slot: Slot,
    /// The session's config (from the Welcome).
    pub config: SessionConfig,
    /// The session id (the Welcome's header).
    pub session_id: u64,
    /// The Start's timing mode.
    pub timing: protocol::TimingMode,
    /// The Start's instant, µs since the Unix epoch (0 in lockstep).
    pub start_unix_us: u64,
}

/// Why the handshake failed.
#[derive(Debug, Clone, PartialEq)]
pub enum JoinFailure {
    /// Nothing usable arrived before the join timeout.
    NoAnswer,
    /// The server refused (a verified Reject, or, at the timeout, the last
    /// unauthenticated one, with a hint in the text).
    Refused(RejectReason, String),
    /// The session we were welcomed into ended before it started.
    EndedBeforeStart(LeaveReason, String),
}

/// What the shell should do next.
#[derive(Debug, Clone, PartialEq)]
pub enum JoinStep {
    /// Send the Join now, with this cookie in its token (none before a Retry).
    Send(Option<Cookie>),
    /// Wait for a datagram until `until_us`, then poll again.
    Wait {
        /// Poll again at this instant, µs.
        until_us: u64,
    },
    /// Joined: both Welcome and Start are in (boxed: a config is large).
    Done(Box<Joined>),
    /// Give up.
    Failed(JoinFailure),
}

/// The handshake's state.
#[derive(Debug, Clone)]
pub struct JoinCore {
    deadline_us: u64,
    retransmit_us: u64,
    last_join_us: Option<u64>,
    send_now: bool,
    cookie: Option<Cookie>,
    welcome: Option<(Slot, SessionConfig, u64)>,
    start: Option<(protocol::TimingMode, u64)>,
    unverified: Option<Reject>,
    failed: Option<JoinFailure>,
}

impl JoinCore {
    /// A handshake started at `now_us` that gives up after `timeout_us` and sends the
    /// Join again every `retransmit_us` until Welcome and Start are both in.
    pub fn new(now_us: u64, timeout_us: u64, retransmit_us: u64) -> JoinCore {
        JoinCore {
            deadline_us: now_us.saturating_add(timeout_us),
            retransmit_us: retransmit_us.max(1),
            last_join_us: None,
            send_now: true,
            cookie: None,
            welcome: None,
            start: None,
            unverified: None,
            failed: None,
        }
    }

    /// The next step at `now_us`. After a [`JoinStep::Send`] the shell sends and
    /// calls [`JoinCore::sent`].
    pub fn poll(&mut self, now_us: u64) -> JoinStep {
        if let Some(f) = &self.failed {
            return JoinStep::Failed(f.clone());
        }
        if let (Some((slot, config, session_id)), Some((timing, start_unix_us))) =
            (&self.welcome, self.start)
        {
            return JoinStep::Done(Box::new(Joined {
                slot: *slot,
                config: config.clone(),
                session_id: *session_id,
                timing,
                start_unix_us,
            }));
        }
        if now_us >= self.deadline_us {
            let f = match &self.unverified {
                Some(r) => JoinFailure::Refused(
                    r.reason,
                    format!("{} (unauthenticated answer: is the secret right?)", r.text),
                ),
                None => JoinFailure::NoAnswer,
            };
            self.failed = Some(f.clone());
            return JoinStep::Failed(f);
        }
        let due = self
            .last_join_us
            .map_or(0, |t| t.saturating_add(self.retransmit_us));
        if self.send_now || now_us >= due {
            return JoinStep::Send(self.cookie);
        }
        JoinStep::Wait {
            until_us: due.min(self.deadline_us),
        }
    }

    /// The Join was sent at `now_us`.
    pub fn sent(&mut self, now_us: u64) {
        self.last_join_us = Some(now_us);
        self.send_now = false;
    }

    /// A packet from the server that decoded (and, with a secret, verified).
    pub fn on_packet(&mut self, p: &Packet) {
        if p.header.sender != Sender::Server || self.failed.is_some() {
            return;
        }
        match &p.message {
            Message::Welcome(w) => {
                self.welcome = Some((w.slot, w.config.clone(), p.header.session_id));
            }
            // A Start may overtake its Welcome (reordering links): keep it.
            Message::Start(s) => self.start = Some((s.timing, s.start_unix_us)),
            Message::Reject(r) => {
                self.failed = Some(JoinFailure::Refused(r.reason, r.text.clone()));
            }
            // The server verifies our address first: Join again at once, with its
            // cookie.
            Message::Retry(r) => {
                self.cookie = Some(r.cookie);
                self.send_now = true;
            }
            // The session we were welcomed into ended (its join timeout, a shutdown):
            // joining again would only create a new session nobody waits in.
            Message::Leave(l)
                if self
                    .welcome
                    .as_ref()
                    .is_some_and(|w| w.2 == p.header.session_id) =>
            {
                self.failed = Some(JoinFailure::EndedBeforeStart(l.reason, l.text.clone()));
            }
            _ => {}
        }
    }

    /// A Reject that did not verify (e.g. an answer to a Join made with the wrong
    /// secret): kept as advice for the timeout's message, never acted on.
    pub fn on_unverified_reject(&mut self, r: Reject) {
        self.unverified = Some(r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::*;

    const MS: u64 = 1000;

    fn from_server(session_id: u64, m: Message) -> Packet {
        Packet::new(
            Header {
                sender: Sender::Server,
                session_id,
                tick: 0,
                seq: 0,
                config_hash: 0,
            },
            m,
        )
    }

    fn config() -> SessionConfig {
        SessionConfig {
            scheme: Default::default(),
            plant: "thesis-x".into(),
            period_s: 0.001,
            delay_ticks: 1,
            ke: 1.0,
            be: 17.0,
            k: 10.0,
            b: 0.0,
            ks: 1.0,
            axes: Axes::X,
            timing: TimingMode::Realtime,
            duration_ticks: 1000,
            profiles: [HumanForceProfile::step(1.0, 0); 2],
            jitter: JitterSpec::NONE,
        }
    }

    fn welcome(sid: u64) -> Packet {
        from_server(
            sid,
            Message::Welcome(Welcome {
                slot: Slot::Two,
                config: config(),
            }),
        )
    }

    fn start(sid: u64) -> Packet {
        from_server(
            sid,
            Message::Start(Start {
                start_tick: 0,
                timing: TimingMode::Realtime,
                start_unix_us: 77,
            }),
        )
    }

    fn send(j: &mut JoinCore, now: u64) -> Option<Cookie> {
        match j.poll(now) {
            JoinStep::Send(c) => {
                j.sent(now);
                c
            }
            s => panic!("expected Send at {now}, got {s:?}"),
        }
    }

    #[test]
    fn joins_through_the_retry_with_its_cookie_and_ends_on_welcome_and_start() {
        let mut j = JoinCore::new(0, 5000 * MS, 10 * MS);
        assert_eq!(send(&mut j, 0), None, "the first Join has no cookie");
        assert_eq!(j.poll(MS), JoinStep::Wait { until_us: 10 * MS });
        j.on_packet(&from_server(0, Message::Retry(Retry { cookie: [7; 12] })));
        // At once, not at the next retransmission, and with the cookie.
        assert_eq!(send(&mut j, 2 * MS), Some([7; 12]));
        // Start before Welcome (reordering): kept; not done until both are in.
        j.on_packet(&start(4));
        assert_eq!(j.poll(3 * MS), JoinStep::Wait { until_us: 12 * MS });
        // Retransmission keeps the cookie.
        assert_eq!(send(&mut j, 12 * MS), Some([7; 12]));
        j.on_packet(&welcome(4));
        match j.poll(13 * MS) {
            JoinStep::Done(d) => {
                assert_eq!((d.slot, d.session_id, d.start_unix_us), (Slot::Two, 4, 77));
            }
            s => panic!("{s:?}"),
        }
    }

    #[test]
    fn a_leave_after_the_welcome_ends_the_join_but_not_before_or_for_another_session() {
        let leave = |sid| {
            from_server(
                sid,
                Message::Leave(Leave {
                    reason: LeaveReason::Timeout,
                    text: "session never started".into(),
                }),
            )
        };
        let mut j = JoinCore::new(0, 5000 * MS, 10 * MS);
        send(&mut j, 0);
        j.on_packet(&leave(4)); // not welcomed yet: not ours
        assert!(matches!(j.poll(MS), JoinStep::Wait { .. }));
        j.on_packet(&welcome(4));
        j.on_packet(&leave(5)); // another session
        assert!(matches!(j.poll(2 * MS), JoinStep::Wait { .. }));
        j.on_packet(&leave(4));
        assert_eq!(
            j.poll(3 * MS),
            JoinStep::Failed(JoinFailure::EndedBeforeStart(
                LeaveReason::Timeout,
                "session never started".into()
            ))
        );
        // A Start arriving after the end does not revive it.
        j.on_packet(&start(4));
        assert!(matches!(j.poll(4 * MS), JoinStep::Failed(_)));
    }

    #[test]
    fn rejects_and_the_timeout() {
        let reject = from_server(
            0,
            Message::Reject(Reject {
                reason: RejectReason::SlotTaken,
                text: "taken".into(),
            }),
        );
        let mut j = JoinCore::new(0, 100 * MS, 10 * MS);
        send(&mut j, 0);
        j.on_packet(&reject);
        assert_eq!(
            j.poll(MS),
            JoinStep::Failed(JoinFailure::Refused(
                RejectReason::SlotTaken,
                "taken".into()
            ))
        );
        // Nothing at all: no answer at the deadline, retransmissions before it.
        let mut j = JoinCore::new(0, 100 * MS, 10 * MS);
        for k in 0..10 {
            send(&mut j, k * 10 * MS);
        }
        assert_eq!(j.poll(100 * MS), JoinStep::Failed(JoinFailure::NoAnswer));
        // An unauthenticated Reject is only advice: the Join goes on, and the
        // timeout reports it.
        let mut j = JoinCore::new(0, 100 * MS, 10 * MS);
        send(&mut j, 0);
        j.on_unverified_reject(Reject {
            reason: RejectReason::Unauthorized,
            text: "no".into(),
        });
        assert!(matches!(j.poll(MS), JoinStep::Wait { .. }));
        assert!(
            matches!(j.poll(100 * MS), JoinStep::Failed(JoinFailure::Refused(RejectReason::Unauthorized, t)) if t.contains("secret"))
        );
        // Packets not from the server are ignored.
        let mut j = JoinCore::new(0, 100 * MS, 10 * MS);
        send(&mut j, 0);
        let mut fake = reject;
        fake.header.sender = Sender::User2;
        j.on_packet(&fake);
        assert!(matches!(j.poll(MS), JoinStep::Wait { .. }));
    }
}
