//! What the tick loop holds from the server.

use super::*;
use protocol::SchemeData;

/// Received remote velocities kept for the playout buffer, ticks (the largest
/// playout delay a real-time client honours is one less).
const XJ_RING: usize = sim::netloop::jitter::MAX_PLAYOUT_TICKS as usize + 1;

/// Downlinks of VE ticks later than the local tick wait in a ring of this many slots.
const FUTURE_SLOTS: usize = 64;

/// What the loop holds from the server: the newest VE force and remote velocity at or
/// before the local tick. Downlinks of later VE ticks (the server runs ahead when the
/// other user is ahead) wait in a fixed ring until the local tick reaches them, so a
/// client only ever applies data of a tick <= its own: every run is causal and
/// replayable. No allocation.
pub(super) struct Inbox {
    pub(super) xj: [f64; 3],
    pub(super) xj_tick: Option<u64>,
    /// What the cross-path scheme sent with `xj` (waves, `E_in`).
    pub(super) schemej: SchemeData,
    /// Every received remote velocity (with its scheme data) by tick modulo
    /// [`XJ_RING`] (playout buffer).
    pub(super) ring: [Option<(u64, [f64; 3], SchemeData)>; XJ_RING],
    /// The sample the playout buffer used last (held when nothing fits).
    pub(super) played: Option<(u64, [f64; 3], SchemeData)>,
    pub(super) c: [f64; 3],
    pub(super) c_tick: Option<u64>,
    /// The age of `c`, VE ticks (a lockstep server's downlink delay line, issue #14):
    /// `c` is the VE force of VE tick `c_tick − c_age`.
    pub(super) c_age: u64,
    pub(super) future: [Option<(u64, protocol::Downlink)>; FUTURE_SLOTS],
}

impl Inbox {
    pub(super) fn new() -> Inbox {
        Inbox {
            xj: [0.0; 3],
            xj_tick: None,
            schemej: SchemeData::default(),
            ring: [None; XJ_RING],
            played: None,
            c: [0.0; 3],
            c_tick: None,
            c_age: 0,
            future: [None; FUTURE_SLOTS],
        }
    }

    pub(super) fn take(&mut self, tick: u64, d: &protocol::Downlink) {
        if self.c_tick.is_none_or(|old| tick > old) {
            self.c = d.c;
            self.c_tick = Some(tick);
            self.c_age = d.c_age_ticks();
        }
        if d.xj_tick != NO_TICK && self.xj_tick.is_none_or(|old| d.xj_tick > old) {
            self.xj = d.xj;
            self.xj_tick = Some(d.xj_tick);
            self.schemej = d.schemej;
        }
        if d.xj_tick != NO_TICK {
            self.ring[(d.xj_tick % XJ_RING as u64) as usize] = Some((d.xj_tick, d.xj, d.schemej));
        }
    }

    /// Playout buffer of `delay` ticks at tick `n`: the sample of tick n − delay if it
    /// has arrived, else the newest older one (or the last one played): the sample,
    /// its tick, and whether it was late for the buffer. Never goes back in time.
    /// The VE tick whose force `c` is (None: none yet, or the downlink delay line had
    /// not filled): what the row records as `c_tick`, so the replay uses that tick.
    pub(super) fn c_source_tick(&self) -> Option<u64> {
        self.c_tick.and_then(|t| t.checked_sub(self.c_age))
    }

    pub(super) fn playout(
        &mut self,
        n: u64,
        delay: u64,
    ) -> ([f64; 3], SchemeData, Option<u64>, bool) {
        let Some(want) = n.checked_sub(delay) else {
            return ([0.0; 3], SchemeData::default(), None, false);
        };
        let exact = self.ring[(want % XJ_RING as u64) as usize].filter(|(t, _, _)| *t == want);
        let (pick, late) = match exact {
            Some(s) => (Some(s), false),
            None => (
                self.ring
                    .iter()
                    .flatten()
                    .filter(|(t, _, _)| *t < want)
                    .max_by_key(|(t, _, _)| *t)
                    .copied(),
                true,
            ),
        };
        let pick = match (pick, self.played) {
            (Some(p), Some(q)) if q.0 > p.0 => Some(q),
            (None, q) => q,
            (p, _) => p,
        };
        self.played = pick;
        match pick {
            Some((t, x, s)) => (x, s, Some(t), late),
            None => ([0.0; 3], SchemeData::default(), None, late),
        }
    }

    /// Moves parked downlinks of ticks <= `n` in.
    pub(super) fn release(&mut self, n: u64) {
        for i in 0..FUTURE_SLOTS {
            if let Some((tick, d)) = self.future[i] {
                if tick <= n {
                    self.take(tick, &d);
                    self.future[i] = None;
                }
            }
        }
    }

    /// Files an event at local tick `n`; returns the reason and end text for a Leave.
    pub(super) fn apply(&mut self, ev: NetEvent, n: u64) -> Option<(LeaveReason, String)> {
        match ev {
            NetEvent::Down(tick, d) if tick > n => {
                self.future[(tick % FUTURE_SLOTS as u64) as usize] = Some((tick, d));
                None
            }
            NetEvent::Down(tick, d) => {
                self.take(tick, &d);
                None
            }
            NetEvent::Leave(r, text) => {
                Some((r, format!("server ended the session: {r:?}: {text}")))
            }
        }
    }
}
