//! The live view's state, sans-IO: recorded user rows go in (as the recorders wrote
//! them), one JSON update per frame comes out. It decimates C and X to about
//! [`FRAME_HZ`] points per second of run time (every `stride`-th tick, the same
//! ticks for both users, so the page can align them), keeps the lateness histogram
//! and the effective-delay counts of every row, and reports watchdog and safety
//! events as they start (rising edges of the row flags).

use serde::Serialize;
use sim::netloop::record::{UserRow, FLAG_SAFETY_STOP, FLAG_SKIPPED, FLAG_STALE, FLAG_WATCHDOG};
use std::collections::BTreeMap;

/// Points per second of run time, and frames per second of wall time.
pub const FRAME_HZ: f64 = 30.0;

/// Upper bucket edges of the lateness histogram, µs (the last bucket is open).
pub const LATENESS_EDGES_US: [f64; 8] = [1.0, 5.0, 10.0, 50.0, 100.0, 500.0, 1000.0, 5000.0];

/// The flags that make an event, and its name on the page.
const EVENT_FLAGS: [(u32, &str); 4] = [
    (FLAG_WATCHDOG, "watchdog"),
    (FLAG_STALE, "stale force"),
    (FLAG_SKIPPED, "skipped ticks"),
    (FLAG_SAFETY_STOP, "safety stop"),
];

/// Decimated samples of one user since the last update (x axis).
#[derive(Debug, Default, Clone, PartialEq, Serialize)]
pub struct Points {
    /// Tick numbers.
    pub tick: Vec<u64>,
    /// Nominal times, s.
    pub t_s: Vec<f64>,
    /// VE force `C_x`, N.
    pub c: Vec<f64>,
    /// Device velocity `X_x`, m/s.
    pub x: Vec<f64>,
}

/// An event: a flag that was clear on the user's previous row and is set on this one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// User 1 or 2.
    pub user: u8,
    /// The tick it started at.
    pub tick: u64,
    /// What (`watchdog`, `stale force`, `skipped ticks`, `safety stop`).
    pub kind: &'static str,
}

/// Cumulative statistics of one user.
#[derive(Debug, Default, Clone, PartialEq, Serialize)]
pub struct UserStats {
    /// Rows seen.
    pub rows: u64,
    /// Lateness histogram: counts per bucket of [`LATENESS_EDGES_US`] (one more
    /// bucket for above the last edge).
    pub lateness_counts: Vec<u64>,
    /// Effective delay of the remote velocity: age `tick − xj_tick` in ticks → rows
    /// (`none`: no remote sample yet).
    pub delay_counts: BTreeMap<String, u64>,
}

/// One frame for the page.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Update {
    /// Frame number, from 1.
    pub n: u64,
    /// New points of user 1 and user 2.
    pub points: [Points; 2],
    /// Statistics of user 1 and user 2 so far.
    pub stats: [UserStats; 2],
    /// Events since the last frame.
    pub events: Vec<Event>,
    /// Lateness bucket upper edges, µs.
    pub lateness_edges_us: [f64; 8],
    /// Predicted ρ per tick (None: not known, e.g. `run --server`).
    pub predicted_rho: Option<f64>,
    /// Realized ρ per tick, once `check` has it.
    pub realized_rho: Option<f64>,
    /// The run is over (this is the last frame).
    pub done: bool,
}

/// The decimation stride for period `period_s`: `round(1 / (FRAME_HZ · T))` ticks,
/// at least 1 (33 at T = 1 ms, 3 at T = 10 ms).
pub fn stride_for(period_s: f64) -> u64 {
    ((1.0 / (FRAME_HZ * period_s)).round() as u64).max(1)
}

/// The live view's state.
#[derive(Debug)]
pub struct Feed {
    stride: Option<u64>,
    points: [Points; 2],
    stats: [UserStats; 2],
    last_flags: [u32; 2],
    events: Vec<Event>,
    predicted_rho: Option<f64>,
    realized_rho: Option<f64>,
    frames: u64,
}

impl Feed {
    /// A feed for a run of period `period_s` (None: estimated from the first row
    /// past tick 0) whose prediction is `predicted_rho` (per tick).
    pub fn new(period_s: Option<f64>, predicted_rho: Option<f64>) -> Feed {
        let stats = || UserStats {
            lateness_counts: vec![0; LATENESS_EDGES_US.len() + 1],
            ..Default::default()
        };
        Feed {
            stride: period_s.map(stride_for),
            points: Default::default(),
            stats: [stats(), stats()],
            last_flags: [0; 2],
            events: Vec::new(),
            predicted_rho,
            realized_rho: None,
            frames: 0,
        }
    }

    /// The decimation stride in ticks (see [`stride_for`]); None while the period is
    /// not known.
    #[cfg(test)]
    pub fn stride(&self) -> Option<u64> {
        self.stride
    }

    /// Takes one recorded row of `user` (1 or 2; anything else is ignored).
    pub fn push(&mut self, user: u8, row: &UserRow) {
        let Some(i) = usize::from(user).checked_sub(1).filter(|&i| i < 2) else {
            return;
        };
        if self.stride.is_none() && row.tick > 0 && row.t_s > 0.0 {
            self.stride = Some(stride_for(row.t_s / row.tick as f64));
        }
        if let Some(s) = self.stride {
            if row.tick.is_multiple_of(s) {
                let p = &mut self.points[i];
                p.tick.push(row.tick);
                p.t_s.push(row.t_s);
                p.c.push(row.c[0]);
                p.x.push(row.x[0]);
            }
        }
        let st = &mut self.stats[i];
        st.rows += 1;
        let bucket = LATENESS_EDGES_US
            .iter()
            .position(|&e| row.late_us <= e)
            .unwrap_or(LATENESS_EDGES_US.len());
        st.lateness_counts[bucket] += 1;
        let age = match row.xj_tick {
            Some(j) => row.tick.saturating_sub(j).to_string(),
            None => "none".to_string(),
        };
        *st.delay_counts.entry(age).or_insert(0) += 1;
        for (bit, kind) in EVENT_FLAGS {
            if row.flags & bit != 0 && self.last_flags[i] & bit == 0 {
                self.events.push(Event {
                    user,
                    tick: row.tick,
                    kind,
                });
            }
        }
        self.last_flags[i] = row.flags;
    }

    /// Sets the realized ρ (from `check`).
    pub fn set_realized(&mut self, rho: Option<f64>) {
        self.realized_rho = rho;
    }

    /// The next frame: the points and events since the last one, the statistics so far.
    pub fn take_update(&mut self, done: bool) -> Update {
        self.frames += 1;
        Update {
            n: self.frames,
            points: std::mem::take(&mut self.points),
            stats: self.stats.clone(),
            events: std::mem::take(&mut self.events),
            lateness_edges_us: LATENESS_EDGES_US,
            predicted_rho: self.predicted_rho,
            realized_rho: self.realized_rho,
            done,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(tick: u64, late_us: f64, xj: Option<u64>, flags: u32) -> UserRow {
        UserRow {
            tick,
            t_s: tick as f64 * 0.001,
            late_us,
            xj_tick: xj,
            flags,
            c: [tick as f64, 0.0, 0.0],
            x: [-(tick as f64), 0.0, 0.0],
            ..Default::default()
        }
    }

    #[test]
    fn one_kilohertz_is_decimated_to_every_33rd_tick_for_both_users() {
        assert_eq!(
            (stride_for(0.001), stride_for(0.01), stride_for(1.0)),
            (33, 3, 1)
        );
        // Period unknown: estimated at tick 1, so tick 0 is not a point.
        let mut f = Feed::new(None, Some(0.9));
        for n in 0..1000 {
            f.push(1, &row(n, 0.0, n.checked_sub(1), 0));
            f.push(2, &row(n, 0.0, n.checked_sub(1), 0));
        }
        assert_eq!(f.stride(), Some(33));
        let u = f.take_update(false);
        // Ticks 33, 66, ..., 990 (tick 0 precedes the stride estimate).
        assert_eq!(u.points[0].tick.len(), 30);
        assert_eq!(u.points[0].tick, u.points[1].tick);
        assert!(u.points[0].tick.iter().all(|t| t.is_multiple_of(33)));
        assert_eq!(u.points[0].c[1], 66.0);
        assert_eq!(u.points[0].x[1], -66.0);
        assert_eq!(u.predicted_rho, Some(0.9));
        // Taken: the next frame starts empty but keeps the statistics.
        let u2 = f.take_update(true);
        assert!(u2.points[0].tick.is_empty());
        assert_eq!(u2.stats[0].rows, 1000);
        assert_eq!((u.n, u2.n, u2.done), (1, 2, true));
        // Period known: tick 0 is a point, whichever user comes first.
        let mut f = Feed::new(Some(0.001), None);
        f.push(2, &row(0, 0.0, None, 0));
        f.push(1, &row(0, 0.0, None, 0));
        assert_eq!(f.take_update(false).points[0].tick, vec![0]);
    }

    #[test]
    fn histograms_count_every_row_and_events_are_rising_edges() {
        let mut f = Feed::new(None, None);
        f.push(1, &row(0, 0.5, None, 0));
        f.push(1, &row(1, 7.0, Some(0), FLAG_WATCHDOG));
        f.push(1, &row(2, 7.0, Some(0), FLAG_WATCHDOG));
        f.push(
            1,
            &row(3, 9000.0, Some(1), FLAG_WATCHDOG | FLAG_SAFETY_STOP),
        );
        f.push(2, &row(0, 2.0, None, 0));
        f.push(3, &row(0, 2.0, None, FLAG_SAFETY_STOP)); // no such user: ignored
        let u = f.take_update(false);
        assert_eq!(u.stats[0].lateness_counts, vec![1, 0, 2, 0, 0, 0, 0, 0, 1]);
        assert_eq!(u.stats[1].lateness_counts, vec![0, 1, 0, 0, 0, 0, 0, 0, 0]);
        let d = &u.stats[0].delay_counts;
        assert_eq!((d["none"], d["1"], d["2"]), (1, 1, 2));
        let ev: Vec<(u8, u64, &str)> = u.events.iter().map(|e| (e.user, e.tick, e.kind)).collect();
        assert_eq!(ev, vec![(1, 1, "watchdog"), (1, 3, "safety stop")]);
        assert!(f.take_update(false).events.is_empty());
    }
}
