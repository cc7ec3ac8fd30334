//! One session: a VE object (spring or spring-damper) with two user slots.
//!
//! Sans-IO: every call takes the current time as `now_ms` and returns packets to
//! send; nothing here touches a socket or a clock.
//!
//! **VE tick rule.** VE tick m runs when both users' uplinks for tick m have arrived
//! (lockstep), or, in real-time mode, as soon as either user has sent a later tick
//! (the other's `Y` is then held from its latest uplink, and the row records which
//! tick was used). **Relay.** The downlink of VE tick m carries the other user's
//! `X_j[m + 1 − d]` (the latest one at or before that tick), which the client uses at
//! its tick m + 1: a delay of d ticks, the relay itself giving d = 1.
//!
//! **Watchdog.** In real time, when VE tick m runs while user j's newest uplink is
//! `watchdog_ticks` or more ticks old (default 50 ms), the session is degraded: the
//! row is flagged `FLAG_WATCHDOG` and the downlink to the other user is withheld, so
//! that user's client watchdog ramps its force to zero instead of rendering a spring
//! driven by a stale partner. When j's uplinks catch up, downlinks resume (the
//! client returns bumplessly); the peer timeout still ends a session whose user stays
//! silent. Every change of the degraded state is counted.
//!
//! **Tick claims.** An uplink's tick is a claim the server checks before it stores
//! it: in lockstep a tick more than [`LOCKSTEP_AHEAD`] beyond the next VE tick is
//! refused, and a VE tick runs only when both users' uplinks *for that tick* are in
//! (one tick per complete pair); in real time with a clock bound
//! ([`Session::set_tick_clock`]) a tick beyond the server's own clock plus its slack,
//! or older than the uplink history keeps, is refused, and the VE never runs ahead of
//! that clock. Refusals are counted ([`Session::ticks_refused`]).
//!
//! **Hold, then fade.** The VE does not keep integrating against a silent user's last
//! `Y`: from the VE tick at which user j counts as silent, its `Y_j` goes through the
//! client's force-watchdog state machine (held, ramped to zero over the default ramp
//! time at ≤ 0.1 N per tick, returned bumplessly when uplinks return). The row records the
//! `Y` used and the decision (`FLAG_Y1_STALE`, `FLAG_Y2_STALE`), so the replay runs
//! the same. While either user is silent the VE itself is held
//! ([`sim::netloop::server_step::ve_hold`]): it renders its spring at the state it
//! had and does not integrate the live user's `Y` against the silent partner, which
//! otherwise built up 13–77 N in a 300 ms client stall. The fade then only shapes the
//! return: the VE resumes with the silent user's `Y` coming back from its faded value. Downlinks to the silent user itself are not sent either (a stalled
//! process's socket buffer would fill with them and drop the closing Leave), and the
//! peer timeout's Leave goes to both users, so a client that wakes from a long stall
//! learns that its session ended.

use protocol::{
    Downlink, Header, Leave, LeaveReason, Message, Packet, RejectReason, SessionConfig, Slot,
    SlotRequest, Start, TimingMode, Uplink, NO_TICK,
};
use sim::netloop::record::ServerRow;
use sim::netloop::record::{FLAG_Y1_STALE, FLAG_Y2_STALE};
use sim::netloop::server_step::{ve_hold, ve_step, VeState};
use sim::netloop::watchdog::{ForceWatchdog, WatchdogConfig};
use sim::netloop::LoopConfig;
use std::net::SocketAddr;

/// Downlinks kept per user for retransmission, VE ticks.
const RESEND_RING: usize = 64;

/// Lockstep tick window: an uplink more than this many ticks beyond the next VE tick
/// is refused and counted. An honest lockstep client has one uplink outstanding (it
/// waits for tick n's force before tick n + 1), so its tick is never beyond `next_m`.
pub const LOCKSTEP_AHEAD: u64 = RESEND_RING as u64;

/// Uplinks kept per user, ticks: more than the longest jitter history (cap 1000 ticks
/// plus the delays).
const RING: usize = 2048;

#[derive(Debug, Clone, Copy, Default)]
struct Slotted {
    tick: u64,
    x: [f64; 3],
    y: [f64; 3],
    /// What the cross-path scheme sent with `x` (relayed with it).
    scheme: protocol::SchemeData,
    valid: bool,
}

/// Recent uplinks of one user, indexed by tick modulo [`RING`].
#[derive(Debug, Clone)]
struct History {
    ring: Vec<Slotted>,
    latest: Option<u64>,
}

impl History {
    fn new() -> History {
        History {
            ring: vec![Slotted::default(); RING],
            latest: None,
        }
    }

    fn put(&mut self, tick: u64, x: [f64; 3], y: [f64; 3], scheme: protocol::SchemeData) {
        self.ring[(tick % RING as u64) as usize] = Slotted {
            tick,
            x,
            y,
            scheme,
            valid: true,
        };
        self.latest = Some(self.latest.map_or(tick, |l| l.max(tick)));
    }

    /// The newest entry with tick ≤ t (within the ring's reach).
    fn at_or_before(&self, t: u64) -> Option<Slotted> {
        let latest = self.latest?;
        let start = t.min(latest);
        let lo = start.saturating_sub(RING as u64 - 1);
        let mut k = start;
        loop {
            let s = self.ring[(k % RING as u64) as usize];
            if s.valid && s.tick == k {
                return Some(s);
            }
            if k == lo {
                return None;
            }
            k -= 1;
        }
    }
}

/// A packet to send.
#[derive(Debug, Clone, PartialEq)]
pub struct Outgoing {
    /// Destination.
    pub to: SocketAddr,
    /// The packet.
    pub packet: Packet,
}

/// How a session ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ended {
    /// Why.
    pub reason: LeaveReason,
    /// Detail.
    pub text: String,
}

/// One session's state.
#[derive(Debug)]
pub struct Session {
    id: u64,
    wire: SessionConfig,
    hash: u64,
    cfg: LoopConfig,
    peers: [Option<SocketAddr>; 2],
    last_heard_ms: [u64; 2],
    started: bool,
    ve: VeState,
    next_m: u64,
    hist: [History; 2],
    /// The last [`RESEND_RING`] downlinks sent to each user, by VE tick, for
    /// answering a retransmitted lockstep uplink.
    sent: [Vec<Option<(u64, Downlink)>>; 2],
    seq: u64,
    ended: Option<Ended>,
    peer_timeout_ms: u64,
    done: [bool; 2],
    /// Downlinks sent again for retransmitted lockstep uplinks.
    resent: u64,
    /// Wall-clock start instant sent in Start (real time), µs since the Unix epoch.
    start_unix_us: Option<u64>,
    /// Watchdog: a user whose newest uplink is this many VE ticks old degrades the session.
    watchdog_ticks: u64,
    /// Which users are currently silent beyond `watchdog_ticks`.
    silent: [bool; 2],
    /// Changes of `silent`.
    watchdog_transitions: u64,
    /// When the session was created (server ms) and how long it may wait for its
    /// Start: a session that never starts expires ([`Session::set_join_timeout`]).
    join_deadline_ms: Option<u64>,
    /// Real time: how many ticks the server's clock may be overtaken (`None`: no
    /// clock bound, e.g. sans-IO tests that pass `now_ms = 0`; see
    /// [`Session::set_tick_clock`]).
    clock_slack_ticks: Option<u64>,
    /// Real time: the server's `now_ms` at which tick 0 starts (fixed with the first
    /// Start).
    start_ms: Option<u64>,
    /// Uplinks refused because their tick was outside the allowed window.
    ticks_refused: u64,
    /// Hold/fade of each user's `Y` while that user is silent.
    fade: [ForceWatchdog; 2],
    /// Lockstep force-path delay lines (`cfg.uplink`, `cfg.downlink`; issue #14).
    lines: crate::force_path::ForcePathLines,
    /// The last Leave sent to each user (as sent: header included), so that the
    /// server can answer a retransmitted Join of an ended session with it again
    /// (`crate::ended`).
    leaves: [Option<Packet>; 2],
}

impl Session {
    /// A new, empty session with the server's config.
    pub fn new(id: u64, wire: SessionConfig, cfg: LoopConfig, peer_timeout_ms: u64) -> Session {
        let wd = WatchdogConfig::default_for(cfg.period_s);
        let watchdog_ticks = wd.trip_ticks;
        Session {
            id,
            hash: protocol::config_hash(&wire),
            wire,
            peers: [None, None],
            last_heard_ms: [0, 0],
            started: false,
            ve: VeState::default(),
            next_m: 0,
            hist: [History::new(), History::new()],
            resent: 0,
            sent: [vec![None; RESEND_RING], vec![None; RESEND_RING]],
            seq: 0,
            ended: None,
            peer_timeout_ms,
            done: [false, false],
            start_unix_us: None,
            watchdog_ticks,
            silent: [false; 2],
            watchdog_transitions: 0,
            join_deadline_ms: None,
            clock_slack_ticks: None,
            start_ms: None,
            ticks_refused: 0,
            fade: [ForceWatchdog::new(wd), ForceWatchdog::new(wd)],
            lines: crate::force_path::ForcePathLines::new(&cfg),
            cfg,
            leaves: [None, None],
        }
    }

    /// The session's force-path delays `(uplink u_i, downlink w_i)`, ticks.
    pub fn force_path_ticks(&self) -> ([usize; 2], [usize; 2]) {
        (self.lines.uplink_ticks(), self.lines.downlink_ticks())
    }

    /// Real time: bounds tick claims by the server's own clock. Tick `n` starts
    /// `n` periods after the Start instant; an uplink claiming a tick more than
    /// `slack_ticks` beyond the current one is refused and counted, and the VE never
    /// runs a tick more than `slack_ticks` ahead of the clock (the slack absorbs the
    /// millisecond resolution of `now_ms` and clock offsets between hosts). Without
    /// it a single uplink claiming the last tick made the server run every tick up
    /// to it at once (issue #13: 6.0 MB sent back for 202 B, 1.08 s blocked).
    pub fn set_tick_clock(&mut self, slack_ticks: u64) {
        self.clock_slack_ticks = Some(slack_ticks);
    }

    /// Uplinks refused because their tick was outside the allowed window (lockstep:
    /// more than [`LOCKSTEP_AHEAD`] beyond the next VE tick; real time: beyond the
    /// server's clock plus its slack, or older than the history keeps).
    pub fn ticks_refused(&self) -> u64 {
        self.ticks_refused
    }

    /// Real time with a clock bound: the highest tick the clock allows at `now_ms`
    /// (`None` before the Start instant is known: nothing may run then).
    fn clock_limit(&self, now_ms: u64) -> Option<u64> {
        let slack = self.clock_slack_ticks?;
        let start = self.start_ms?;
        let period_ms = self.wire.period_s * 1000.0;
        let elapsed = now_ms.saturating_sub(start) as f64;
        // Before the start instant the clock is at tick 0.
        let tick = if period_ms > 0.0 {
            (elapsed / period_ms).floor().min(u64::MAX as f64 / 2.0) as u64
        } else {
            0
        };
        Some(tick.saturating_add(slack))
    }

    /// Whether an uplink for `tick` lies in the allowed window (module docs).
    fn tick_in_window(&self, tick: u64, now_ms: u64) -> bool {
        match self.wire.timing {
            TimingMode::Lockstep => tick <= self.next_m.saturating_add(LOCKSTEP_AHEAD),
            TimingMode::Realtime => {
                let not_ahead = match self.clock_slack_ticks {
                    // A clock bound before the start instant is known: refuse.
                    Some(_) => self.clock_limit(now_ms).is_some_and(|l| tick <= l),
                    None => true,
                };
                not_ahead && tick.saturating_add(RING as u64) > self.next_m
            }
        }
    }

    /// A session created at `created_ms` that has not started (both users joined)
    /// `timeout_ms` later ends with reason Timeout at the next [`Session::on_timer`],
    /// telling whoever joined: a half-open session never holds its slots forever.
    pub fn set_join_timeout(&mut self, created_ms: u64, timeout_ms: u64) {
        self.join_deadline_ms = Some(created_ms.saturating_add(timeout_ms));
    }

    /// Ends a session that never started, once its join deadline passed.
    fn expire_unstarted(&mut self, now_ms: u64, out: &mut Vec<Outgoing>) {
        let Some(deadline) = self.join_deadline_ms else {
            return;
        };
        if now_ms <= deadline {
            return;
        }
        let joined = self.peers.iter().filter(|p| p.is_some()).count();
        let text =
            format!("session never started: {joined} of 2 users joined within the join timeout");
        for i in 0..2 {
            self.send(
                out,
                i,
                0,
                Message::Leave(Leave {
                    reason: LeaveReason::Timeout,
                    text: text.clone(),
                }),
            );
        }
        self.ended = Some(Ended {
            reason: LeaveReason::Timeout,
            text,
        });
    }

    /// Sets the watchdog threshold, VE ticks (≥ 1).
    pub fn set_watchdog_ticks(&mut self, ticks: u64) {
        self.watchdog_ticks = ticks.max(1);
    }

    /// Changes of the degraded state so far (a user falling silent or coming back).
    pub fn watchdog_transitions(&self) -> u64 {
        self.watchdog_transitions
    }

    /// Session id.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Config hash every packet must carry.
    pub fn config_hash(&self) -> u64 {
        self.hash
    }

    /// The wire config.
    pub fn wire_config(&self) -> &SessionConfig {
        &self.wire
    }

    /// Address bound to a slot, if any.
    pub fn peer(&self, slot: Slot) -> Option<SocketAddr> {
        self.peers[slot.index()]
    }

    /// Moves `slot` to a new source address (NAT rebinding; the caller has
    /// authenticated the packet that asked for it).
    pub fn rebind(&mut self, slot: Slot, to: SocketAddr) {
        self.peers[slot.index()] = Some(to);
    }

    /// How the session ended, if it did.
    pub fn ended(&self) -> Option<&Ended> {
        self.ended.as_ref()
    }

    /// Next VE tick to run.
    pub fn next_tick(&self) -> u64 {
        self.next_m
    }

    /// Downlinks sent again because a lockstep uplink was retransmitted.
    pub fn resent(&self) -> u64 {
        self.resent
    }

    fn header(&mut self, tick: u64) -> Header {
        self.seq += 1;
        Header {
            sender: protocol::Sender::Server,
            session_id: self.id,
            tick,
            seq: self.seq,
            config_hash: self.hash,
        }
    }

    fn send(&mut self, out: &mut Vec<Outgoing>, slot: usize, tick: u64, m: Message) {
        if let Some(to) = self.peers[slot] {
            let header = self.header(tick);
            let packet = Packet::new(header, m);
            if matches!(packet.message, Message::Leave(_)) {
                self.leaves[slot] = Some(packet.clone());
            }
            out.push(Outgoing { to, packet });
        }
    }

    /// The last Leave this session sent to `slot`, as sent (`None`: it sent none, e.g.
    /// the user left by itself or finished Done).
    pub fn leave_sent(&self, slot: Slot) -> Option<&Packet> {
        self.leaves[slot.index()].as_ref()
    }

    /// The `seq` of the last packet this session sent (0: none yet).
    pub fn last_seq(&self) -> u64 {
        self.seq
    }

    /// Handles a join from `from`. A repeated join from the bound address is answered
    /// again (the Welcome may have been lost). Returns the slot or the refusal.
    pub fn on_join(
        &mut self,
        from: SocketAddr,
        req: SlotRequest,
        now_ms: u64,
        wall_us: u64,
        out: &mut Vec<Outgoing>,
    ) -> Result<Slot, RejectReason> {
        if self.ended.is_some() {
            return Err(RejectReason::UnknownSession);
        }
        let slot = if let Some(i) = self.peers.iter().position(|p| *p == Some(from)) {
            i
        } else {
            let want: &[usize] = match req {
                SlotRequest::Any => &[0, 1],
                SlotRequest::One => &[0],
                SlotRequest::Two => &[1],
            };
            match want.iter().copied().find(|&i| self.peers[i].is_none()) {
                Some(i) => i,
                None if self.peers.iter().all(|p| p.is_some()) => {
                    return Err(RejectReason::SessionFull)
                }
                None => return Err(RejectReason::SlotTaken),
            }
        };
        self.peers[slot] = Some(from);
        self.last_heard_ms[slot] = now_ms;
        let s = if slot == 0 { Slot::One } else { Slot::Two };
        let w = protocol::Welcome {
            slot: s,
            config: self.wire.clone(),
        };
        self.send(out, slot, 0, Message::Welcome(w));
        if self.peers.iter().all(|p| p.is_some()) {
            // Start goes to both when the second user joins; a repeated Join (a lost or
            // reordered Start) is answered with Start again, to that user only once
            // ticks have run. The start instant is fixed by the first Start, so every
            // resent one names the same instant.
            let to: &[usize] = if self.next_m == 0 { &[0, 1] } else { &[slot] };
            {
                self.started = true;
                let start_unix_us = match self.wire.timing {
                    TimingMode::Lockstep => 0,
                    TimingMode::Realtime => {
                        self.start_ms.get_or_insert(
                            now_ms.saturating_add(protocol::START_DELAY.as_millis() as u64),
                        );
                        *self.start_unix_us.get_or_insert(
                            wall_us.saturating_add(protocol::START_DELAY.as_micros() as u64),
                        )
                    }
                };
                for &i in to {
                    self.send(
                        out,
                        i,
                        0,
                        Message::Start(Start {
                            start_tick: 0,
                            timing: self.wire.timing,
                            start_unix_us,
                        }),
                    );
                }
            }
        }
        Ok(s)
    }

    /// Notes that `slot` was heard from (any valid packet).
    pub fn heard(&mut self, slot: Slot, now_ms: u64) {
        self.last_heard_ms[slot.index()] = now_ms;
    }

    /// Handles an uplink of `slot` for `tick`; runs every VE tick that became ready and
    /// appends its row to `rows`.
    pub fn on_uplink(
        &mut self,
        slot: Slot,
        tick: u64,
        up: &Uplink,
        now_ms: u64,
        out: &mut Vec<Outgoing>,
        rows: &mut Vec<ServerRow>,
    ) {
        if self.ended.is_some() || !self.started {
            return;
        }
        let i = slot.index();
        self.last_heard_ms[i] = now_ms;
        if tick >= self.wire.duration_ticks {
            return;
        }
        let realtime = self.wire.timing == TimingMode::Realtime;
        // Lockstep retransmission: an uplink for a VE tick that already ran means its
        // downlink was lost; send it again (the VE tick itself never runs twice).
        if !realtime && tick < self.next_m {
            if let Some((t, dl)) = self.sent[i][(tick % RESEND_RING as u64) as usize] {
                if t == tick {
                    self.resent += 1;
                    self.send(out, i, tick, Message::Downlink(dl));
                }
            }
            return;
        }
        if !self.tick_in_window(tick, now_ms) {
            self.ticks_refused += 1;
            return;
        }
        self.hist[i].put(tick, up.x, up.y, up.scheme);
        let clock = if realtime {
            self.clock_limit(now_ms)
        } else {
            None
        };
        self.advance(clock, out, rows);
    }

    /// Runs every VE tick that is ready: in lockstep one per complete pair of uplinks,
    /// in real time once both users' data reached the tick, or either's passed it, or
    /// (at the end) once both users have finished, on the data that arrived. `clock`:
    /// the real-time clock bound (no VE tick beyond it).
    fn advance(&mut self, clock: Option<u64>, out: &mut Vec<Outgoing>, rows: &mut Vec<ServerRow>) {
        let realtime = self.wire.timing == TimingMode::Realtime;
        let finished = self.done.iter().all(|&d| d);
        loop {
            let m = self.next_m;
            if m >= self.wire.duration_ticks || clock.is_some_and(|c| m > c) {
                break;
            }
            let ready = if realtime {
                let l = [self.hist[0].latest, self.hist[1].latest];
                let has = |k: usize| l[k].is_some_and(|t| t >= m);
                let ahead = |k: usize| l[k].is_some_and(|t| t > m);
                (has(0) && has(1)) || ahead(0) || ahead(1) || finished
            } else {
                // Lockstep: one VE tick per complete pair of uplinks for that tick.
                let exact = |k: usize| self.hist[k].at_or_before(m).is_some_and(|s| s.tick == m);
                exact(0) && exact(1)
            };
            if !ready {
                break;
            }
            self.run_ve_tick(m, out, rows);
            self.next_m += 1;
        }
        // In lockstep the session outlives its last VE tick: a user whose last
        // downlink was lost sends its uplink again and must get the stored downlink,
        // so the session ends when both users have left (Done), or by the peer timeout.
        if realtime && self.next_m >= self.wire.duration_ticks && self.ended.is_none() {
            self.ended = Some(Ended {
                reason: LeaveReason::Done,
                text: format!("all {} ticks done", self.wire.duration_ticks),
            });
        }
    }

    fn run_ve_tick(&mut self, m: u64, out: &mut Vec<Outgoing>, rows: &mut Vec<ServerRow>) {
        let y1 = self.hist[0].at_or_before(m);
        let y2 = self.hist[1].at_or_before(m);
        let yv = |s: Option<Slotted>| s.map(|s| s.y).unwrap_or([0.0; 3]);
        let mut degraded = false;
        if self.wire.timing == TimingMode::Realtime {
            for j in 0..2 {
                let age = self.hist[j].latest.map_or(m + 1, |t| m.saturating_sub(t));
                let silent = age >= self.watchdog_ticks;
                if silent != self.silent[j] {
                    self.silent[j] = silent;
                    self.watchdog_transitions += 1;
                }
                degraded |= silent;
            }
        }
        // Hold, then fade, a silent user's Y (bit-exact pass-through otherwise).
        let y1v = self.fade[0].apply_stale(self.silent[0], yv(y1)).force;
        let y2v = self.fade[1].apply_stale(self.silent[1], yv(y2)).force;
        // Lockstep force-path delays: the VE uses Y_i[m − u_i] (pass-through at u = 0).
        let (y1v, y2v) = (self.lines.up(0, y1v), self.lines.up(1, y2v));
        // While either user is silent the VE is held: it does not integrate the live
        // user's Y against a partner whose data has stopped (the faded Y still
        // returns bumplessly when the uplinks do).
        let (c1, c2, v) = if self.silent[0] || self.silent[1] {
            ve_hold(&self.ve, &self.cfg.ve)
        } else {
            ve_step(&mut self.ve, &self.cfg.ve, self.cfg.period_s, y1v, y2v)
        };
        // ... and user i applies C_i[m − w_i] at its tick m.
        let c_sent = [self.lines.down(0, c1), self.lines.down(1, c2)];
        let y_tick = |k: usize, s: Option<Slotted>| {
            if self.lines.is_empty() {
                s.map(|s| s.tick)
            } else {
                self.lines.up_tick(k, m)
            }
        };
        let (y1_tick, y2_tick) = (y_tick(0, y1), y_tick(1, y2));
        let held = y1.is_none_or(|s| s.tick != m) || y2.is_none_or(|s| s.tick != m);
        let stale_flags = if self.silent[0] { FLAG_Y1_STALE } else { 0 }
            | if self.silent[1] { FLAG_Y2_STALE } else { 0 };
        let mut row = ServerRow {
            tick: m,
            t_s: m as f64 * self.cfg.period_s,
            y1: y1v,
            y2: y2v,
            v,
            c1,
            y1_tick,
            y2_tick,
            flags: if held {
                sim::netloop::record::FLAG_Y_HELD
            } else {
                0
            } | if degraded {
                sim::netloop::record::FLAG_WATCHDOG
            } else {
                0
            } | stale_flags,
            ..ServerRow::default()
        };
        let realtime = self.wire.timing == TimingMode::Realtime;
        // What each downlink relays, recorded in the row (None: withheld or no
        // sample): `relayed[i]` is X_j sent to user i.
        let mut relayed: [Option<Slotted>; 2] = [None; 2];
        for i in 0..2 {
            let j = 1 - i;
            if self.silent[j] || self.silent[i] {
                // Withheld: user i's client watchdog ramps its force down (j silent),
                // or user i itself is silent and not reading.
                continue;
            }
            // The downlink of VE tick m is applied at the user's tick m + 1; the
            // cross path is d + u_j + w_i (d itself without force-path delays). With
            // tick-domain jitter the sample is chosen by the same function the
            // offline simulator uses (direction i carries X_j to user i).
            // In real time the relay sends the newest sample and the client's playout
            // buffer (if any) does the rest.
            let want = sim::netloop::relay::wanted_tick(&self.cfg, i, m, !realtime);
            let xj = want.and_then(|t| self.hist[j].at_or_before(t));
            relayed[i] = xj;
            let dl = Downlink {
                // The scheme's data of the same sample (waves, E_in), relayed as is.
                schemej: xj.map(|s| s.scheme).unwrap_or_default(),
                c: c_sent[i],
                xj: xj.map(|s| s.x).unwrap_or([0.0; 3]),
                xj_tick: xj.map(|s| s.tick).unwrap_or(NO_TICK),
                flags: Downlink::with_c_age(0, self.lines.downlink_ticks()[i]),
            };
            self.sent[i][(m % RESEND_RING as u64) as usize] = Some((m, dl));
            self.send(out, i, m, Message::Downlink(dl));
        }
        // X_1 went to user 2 (direction 1), X_2 to user 1 (direction 0).
        let x = |s: Option<Slotted>| s.map_or([0.0; 3], |s| s.x);
        (row.x1, row.x1_tick) = (x(relayed[1]), relayed[1].map(|s| s.tick));
        (row.x2, row.x2_tick) = (x(relayed[0]), relayed[0].map(|s| s.tick));
        rows.push(row);
    }

    /// Handles a Leave from `slot`: the session ends and the other user is told. When
    /// both users have finished a real-time session, the VE ticks not run yet run on
    /// the data that arrived (rows appended to `rows`): a last uplink delayed or
    /// reordered behind its sender's Leave would otherwise leave `server.csv` short of
    /// the session's ticks. Such a tick uses the newest Y that arrived, recorded with
    /// its tick and `FLAG_Y_HELD`, so the replay reproduces it; the late uplink itself
    /// arrives after the end and is not used.
    pub fn on_leave(
        &mut self,
        slot: Slot,
        leave: &Leave,
        out: &mut Vec<Outgoing>,
        rows: &mut Vec<ServerRow>,
    ) {
        if self.ended.is_some() {
            return;
        }
        if leave.reason == LeaveReason::Done {
            // A user that finished its ticks; the session ends when both have.
            self.done[slot.index()] = true;
            self.last_heard_ms[slot.index()] = u64::MAX / 2;
            let all_done = self.done.iter().all(|&d| d);
            if all_done && self.wire.timing == TimingMode::Realtime && self.started {
                self.advance(None, out, rows);
                if self.ended.is_some() {
                    return;
                }
            }
            if self.done.iter().all(|&d| d) {
                self.ended = Some(Ended {
                    reason: LeaveReason::Done,
                    text: "both users finished".into(),
                });
            }
            return;
        }
        let other = slot.other().index();
        let text = format!(
            "user {} left: {:?} {}",
            slot.index() + 1,
            leave.reason,
            leave.text
        );
        let reason = leave.reason;
        self.send(
            out,
            other,
            self.next_m,
            Message::Leave(Leave {
                reason,
                text: text.clone(),
            }),
        );
        self.ended = Some(Ended { reason, text });
    }

    /// Periodic check: a started session whose peer is silent for longer than the
    /// timeout ends, and the other peer is told; a session that has not started by
    /// its join deadline ([`Session::set_join_timeout`]) ends and whoever joined is told.
    pub fn on_timer(&mut self, now_ms: u64, out: &mut Vec<Outgoing>) {
        if self.ended.is_some() {
            return;
        }
        if !self.started {
            self.expire_unstarted(now_ms, out);
            return;
        }
        for i in 0..2 {
            if !self.done[i] && now_ms.saturating_sub(self.last_heard_ms[i]) > self.peer_timeout_ms
            {
                let text = format!(
                    "user {} silent for more than {} ms at VE tick {}",
                    i + 1,
                    self.peer_timeout_ms,
                    self.next_m
                );
                // Both users are told: the silent one may only be stalled, and learns
                // on waking that its session ended.
                for k in [1 - i, i] {
                    self.send(
                        out,
                        k,
                        self.next_m,
                        Message::Leave(Leave {
                            reason: LeaveReason::Timeout,
                            text: text.clone(),
                        }),
                    );
                }
                self.ended = Some(Ended {
                    reason: LeaveReason::Timeout,
                    text,
                });
                return;
            }
        }
    }

    /// Server shutdown: tells both peers.
    pub fn shutdown(&mut self, out: &mut Vec<Outgoing>) {
        for i in 0..2 {
            self.send(
                out,
                i,
                self.next_m,
                Message::Leave(Leave {
                    reason: LeaveReason::Shutdown,
                    text: "server shutting down".into(),
                }),
            );
        }
        if self.ended.is_none() {
            self.ended = Some(Ended {
                reason: LeaveReason::Shutdown,
                text: "server shut down".into(),
            });
        }
    }
}
