//! Pure deadline arithmetic for the pacer: absolute deadlines, the skip
//! policy for overruns and the miss counters.
//!
//! Nothing in this file reads the clock or sleeps: every decision takes the
//! current time as an argument, so the policy is unit-tested with synthetic
//! instants (see the tests at the bottom).

use std::time::{Duration, Instant};

/// Timing of one served tick, as returned by [`super::Pacer::wait_next`] and
/// [`DeadlineSchedule::poll`].
///
/// All `*_us` fields are in microseconds (µs). The struct is `Copy` and holds
/// no heap data, so producing it allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickTiming {
    /// Consecutive count of served ticks (loop iterations), starting at 0.
    /// Never has gaps, even when deadlines were skipped.
    pub tick: u64,
    /// Which period boundary this tick served: its deadline is
    /// `origin + deadline_index * period`. Starts at 0 and jumps forward when
    /// deadlines are skipped, so `deadline_index == tick + skipped_total`.
    pub deadline_index: u64,
    /// The absolute deadline this tick served.
    pub deadline: Instant,
    /// When the pacer observed the deadline as reached (the last clock read
    /// of the spin loop, or the entry time if the deadline had already
    /// passed).
    pub woke: Instant,
    /// Lateness of this tick, `woke - deadline`, in µs. Always `>= 0` and,
    /// because of the skip policy, always `< period`.
    pub late_us: f64,
    /// `true` when this tick was served more than half a period late
    /// (`late_us > period / 2`).
    pub missed: bool,
    /// Number of deadlines dropped by the skip policy immediately before this
    /// tick (0 on a normal tick). These deadlines are never served; they are
    /// counted in `missed_total`.
    pub skipped: u64,
    /// How far behind the loop was, in µs, when it noticed: the time from the
    /// first deadline it owed to the moment the lag was detected. Equals
    /// `late_us` when `skipped == 0`; for a skip it is the length of the
    /// stall (e.g. ≈ 15 000 µs after a 15 ms VM freeze).
    pub stall_us: f64,
    /// Deadlines missed since the schedule started, in ticks: skipped
    /// deadlines plus served ticks that had `missed == true`.
    pub missed_total: u64,
    /// Deadlines skipped since the schedule started (sum of `skipped`).
    pub skipped_total: u64,
    /// Largest `stall_us` seen since the schedule started, in µs.
    pub max_stall_us: f64,
}

/// What [`DeadlineSchedule::poll`] decided for a given `now`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Poll {
    /// The pending deadline is in the future: wait until this instant, then
    /// poll again.
    Wait(Instant),
    /// The pending deadline is reached; the tick is served with this timing
    /// and the schedule has advanced to the next deadline.
    Ready(TickTiming),
}

/// Absolute-deadline schedule with the "skip" overrun policy.
///
/// Deadline `k` is `origin + k * period` (computed by `next += period`, i.e.
/// integer nanoseconds, so it never drifts). The schedule always has one
/// *pending* deadline `D_i`; [`poll`](Self::poll) with the current time
/// decides:
///
/// * `now < D_i` → [`Poll::Wait`]`(D_i)`.
/// * `D_i <= now < D_i + period` → the tick is served late by
///   `now - D_i` (< one period) and the pending deadline becomes `D_{i+1}`.
///   It is flagged `missed` if the lateness exceeds `period / 2`.
/// * `now >= D_i + period` (more than one full period behind — a VM stall or
///   an overrunning loop body) → **skip**: every deadline that has already
///   passed, `D_i ..= D_m` with `D_m <= now < D_{m+1}`, is dropped
///   (`floor((now - D_i) / period) + 1` deadlines), counted in
///   `skipped`/`missed_total`, and the pending deadline is re-based to
///   `D_{m+1}`, the next period boundary after `now`. The result is
///   [`Poll::Wait`]`(D_{m+1})`; the tick served there reports `skipped` and
///   `stall_us`. There is never a silent burst of catch-up ticks.
///
/// Example (1 ms period): the tick at `D_5` returns on time, the loop body
/// runs 0.2 ms, then the VM freezes for 15 ms, so the pacer next looks at the
/// clock at `D_5 + 15.2 ms`. Deadlines `D_6 ..= D_20` (the 15 that passed
/// during the freeze) are skipped and the next tick serves `D_21` with
/// `skipped == 15`, `stall_us ≈ 14 200` (`now - D_6`).
#[derive(Debug, Clone)]
pub struct DeadlineSchedule {
    period: Duration,
    half_period: Duration,
    /// Pending deadline `D_{next_index}`.
    next: Instant,
    next_index: u64,
    ticks: u64,
    missed_total: u64,
    skipped_total: u64,
    max_stall: Duration,
    /// Skips accumulated while waiting for the pending deadline.
    pending_skipped: u64,
    /// First deadline owed when the current wait started skipping.
    owed_since: Option<Instant>,
    /// Lag at the most recent skip detection.
    pending_stall: Duration,
}

impl DeadlineSchedule {
    /// Creates a schedule whose deadline 0 is `origin` (so a `poll(origin)`
    /// serves tick 0 immediately) and whose deadlines are spaced by `period`.
    ///
    /// # Panics
    /// If `period` is zero.
    pub fn new(origin: Instant, period: Duration) -> Self {
        assert!(!period.is_zero(), "pacer period must be non-zero");
        Self {
            period,
            half_period: period / 2,
            next: origin,
            next_index: 0,
            ticks: 0,
            missed_total: 0,
            skipped_total: 0,
            max_stall: Duration::ZERO,
            pending_skipped: 0,
            owed_since: None,
            pending_stall: Duration::ZERO,
        }
    }

    /// The period between deadlines.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// The pending (not yet served) deadline.
    pub fn next_deadline(&self) -> Instant {
        self.next
    }

    /// Index of the pending deadline (see [`TickTiming::deadline_index`]).
    pub fn next_index(&self) -> u64 {
        self.next_index
    }

    /// Number of ticks served so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Deadlines missed so far (skipped + served more than `period / 2`
    /// late), in ticks.
    pub fn missed_total(&self) -> u64 {
        self.missed_total
    }

    /// Deadlines skipped so far, in ticks.
    pub fn skipped_total(&self) -> u64 {
        self.skipped_total
    }

    /// Largest stall seen so far (see [`TickTiming::stall_us`]).
    pub fn max_stall(&self) -> Duration {
        self.max_stall
    }

    /// Applies the policy documented on [`DeadlineSchedule`] for the current
    /// time `now`. Pure arithmetic: no clock reads, no allocation.
    pub fn poll(&mut self, now: Instant) -> Poll {
        if now < self.next {
            return Poll::Wait(self.next);
        }
        let late = now - self.next;
        if late >= self.period {
            self.skip_backlog(now, late);
            return Poll::Wait(self.next);
        }
        Poll::Ready(self.serve(now, late))
    }

    /// Drops every deadline `<= now` and re-bases to the next boundary.
    fn skip_backlog(&mut self, now: Instant, late: Duration) {
        let owed = *self.owed_since.get_or_insert(self.next);
        // Whole periods elapsed since the pending deadline; the pending one
        // itself is dropped too, hence the +1.
        let behind = duration_div(late, self.period);
        let dropped = behind.saturating_add(1);
        self.next += mul_duration(self.period, dropped);
        self.next_index = self.next_index.saturating_add(dropped);
        self.pending_skipped = self.pending_skipped.saturating_add(dropped);
        self.pending_stall = now - owed;
    }

    fn serve(&mut self, now: Instant, late: Duration) -> TickTiming {
        let skipped = self.pending_skipped;
        let stall = if skipped > 0 {
            self.pending_stall
        } else {
            late
        };
        let missed = late > self.half_period;
        self.skipped_total = self.skipped_total.saturating_add(skipped);
        self.missed_total = self
            .missed_total
            .saturating_add(skipped)
            .saturating_add(u64::from(missed));
        self.max_stall = self.max_stall.max(stall);
        let timing = TickTiming {
            tick: self.ticks,
            deadline_index: self.next_index,
            deadline: self.next,
            woke: now,
            late_us: as_us(late),
            missed,
            skipped,
            stall_us: as_us(stall),
            missed_total: self.missed_total,
            skipped_total: self.skipped_total,
            max_stall_us: as_us(self.max_stall),
        };
        self.ticks += 1;
        self.next += self.period;
        self.next_index = self.next_index.saturating_add(1);
        self.pending_skipped = 0;
        self.owed_since = None;
        self.pending_stall = Duration::ZERO;
        timing
    }
}

/// `d` in microseconds.
pub(crate) fn as_us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

/// `floor(a / b)` for durations (b non-zero).
fn duration_div(a: Duration, b: Duration) -> u64 {
    u64::try_from(a.as_nanos() / b.as_nanos()).unwrap_or(u64::MAX)
}

/// `d * n`, saturating at `Duration::MAX`.
fn mul_duration(d: Duration, n: u64) -> Duration {
    let nanos = d.as_nanos().saturating_mul(u128::from(n));
    match u64::try_from(nanos / 1_000_000_000) {
        // The remainder is < 1e9, so it fits in u32.
        Ok(secs) => Duration::new(secs, (nanos % 1_000_000_000) as u32),
        Err(_) => Duration::MAX,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);

    fn us(n: u64) -> Duration {
        Duration::from_micros(n)
    }

    fn ready(p: Poll) -> TickTiming {
        match p {
            Poll::Ready(t) => t,
            Poll::Wait(d) => panic!("expected Ready, got Wait({d:?})"),
        }
    }

    fn wait(p: Poll) -> Instant {
        match p {
            Poll::Wait(d) => d,
            Poll::Ready(t) => panic!("expected Wait, got Ready({t:?})"),
        }
    }

    #[test]
    fn on_time_ticks_are_consecutive_and_drift_free() {
        let t0 = Instant::now();
        let mut s = DeadlineSchedule::new(t0, MS);
        for k in 0..1000u64 {
            let deadline = t0 + MS * k as u32;
            if k > 0 {
                // Polling just before the deadline must ask to wait for it.
                assert_eq!(wait(s.poll(deadline - us(1))), deadline);
            }
            // Wake 30 µs late every time: must not accumulate.
            let t = ready(s.poll(deadline + us(30)));
            assert_eq!(t.tick, k);
            assert_eq!(t.deadline_index, k);
            assert_eq!(t.deadline, deadline);
            assert!((t.late_us - 30.0).abs() < 1e-6);
            assert!(!t.missed);
            assert_eq!(t.skipped, 0);
        }
        assert_eq!(s.next_deadline(), t0 + MS * 1000);
        assert_eq!(s.missed_total(), 0);
    }

    #[test]
    fn exact_deadline_is_ready_with_zero_lateness() {
        let t0 = Instant::now();
        let mut s = DeadlineSchedule::new(t0, MS);
        let t = ready(s.poll(t0));
        assert_eq!(t.late_us, 0.0);
        assert_eq!(t.tick, 0);
        assert_eq!(wait(s.poll(t0)), t0 + MS);
    }

    #[test]
    fn late_less_than_a_period_is_served_and_missed_above_half() {
        let t0 = Instant::now();
        let mut s = DeadlineSchedule::new(t0, MS);
        ready(s.poll(t0));
        // 300 µs late: served, not missed.
        let t = ready(s.poll(t0 + MS + us(300)));
        assert_eq!((t.deadline_index, t.skipped, t.missed), (1, 0, false));
        // Exactly half a period: not missed (rule is strictly greater).
        let t = ready(s.poll(t0 + MS * 2 + us(500)));
        assert!(!t.missed);
        // 700 µs late: served immediately (no skip), but missed.
        let t = ready(s.poll(t0 + MS * 3 + us(700)));
        assert_eq!((t.deadline_index, t.skipped, t.missed), (3, 0, true));
        assert!((t.stall_us - 700.0).abs() < 1e-6);
        assert_eq!(t.missed_total, 1);
        // Next deadline is still on the grid.
        assert_eq!(s.next_deadline(), t0 + MS * 4);
    }

    #[test]
    fn fifteen_ms_stall_skips_exactly_the_fifteen_passed_deadlines() {
        let t0 = Instant::now();
        let mut s = DeadlineSchedule::new(t0, MS);
        for k in 0..=5u32 {
            ready(s.poll(t0 + MS * k));
        }
        // Tick 5 served at D5; body runs 0.2 ms; VM freezes 15 ms.
        let now = t0 + MS * 5 + us(200) + MS * 15;
        let rebased = wait(s.poll(now));
        assert_eq!(rebased, t0 + MS * 21, "next boundary after now");
        assert_eq!(s.next_index(), 21);
        let t = ready(s.poll(rebased + us(10)));
        assert_eq!(t.tick, 6, "tick numbering stays consecutive");
        assert_eq!(t.deadline_index, 21);
        assert_eq!(t.skipped, 15); // D6..=D20
        assert!(!t.missed);
        assert!((t.late_us - 10.0).abs() < 1e-6);
        assert!((t.stall_us - 14_200.0).abs() < 1e-6); // now - D6
        assert_eq!(t.missed_total, 15);
        assert_eq!(t.skipped_total, 15);
        assert!((t.max_stall_us - 14_200.0).abs() < 1e-6);
        assert_eq!(t.deadline_index, t.tick + t.skipped_total);
    }

    #[test]
    fn exactly_one_period_behind_skips() {
        let t0 = Instant::now();
        let mut s = DeadlineSchedule::new(t0, MS);
        ready(s.poll(t0));
        // Pending D1; now == D2 exactly: D1 and D2 have both passed.
        assert_eq!(wait(s.poll(t0 + MS * 2)), t0 + MS * 3);
        let t = ready(s.poll(t0 + MS * 3));
        assert_eq!((t.deadline_index, t.skipped), (3, 2));
        // Just under one period behind: no skip.
        let t = ready(s.poll(t0 + MS * 4 + us(999)));
        assert_eq!((t.deadline_index, t.skipped, t.missed), (4, 0, true));
    }

    #[test]
    fn repeated_stalls_while_waiting_accumulate() {
        let t0 = Instant::now();
        let mut s = DeadlineSchedule::new(t0, MS);
        ready(s.poll(t0));
        // Pending D1. First look at D1 + 3.5 ms → drop D1..=D4, wait D5.
        assert_eq!(wait(s.poll(t0 + us(4_500))), t0 + MS * 5);
        // Stalled again while waiting for D5: wake at D5 + 2.1 ms → drop
        // D5..=D7, wait D8.
        assert_eq!(wait(s.poll(t0 + us(7_100))), t0 + MS * 8);
        let t = ready(s.poll(t0 + MS * 8 + us(5)));
        assert_eq!(t.tick, 1);
        assert_eq!(t.deadline_index, 8);
        assert_eq!(t.skipped, 7);
        // Stall measured from the first owed deadline D1 to the last
        // detection at 7.1 ms.
        assert!((t.stall_us - 6_100.0).abs() < 1e-6);
        // Next tick is normal again and reports no skip.
        let t = ready(s.poll(t0 + MS * 9));
        assert_eq!((t.tick, t.deadline_index, t.skipped), (2, 9, 0));
        assert_eq!(t.stall_us, 0.0);
        assert!((t.max_stall_us - 6_100.0).abs() < 1e-6);
        assert_eq!(t.missed_total, 7);
    }

    #[test]
    fn deadline_index_invariant_over_random_walk() {
        // Deterministic pseudo-random wake offsets, including stalls.
        let t0 = Instant::now();
        let mut s = DeadlineSchedule::new(t0, us(1000));
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut now = t0;
        let mut last_tick = None;
        for _ in 0..5000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let jitter = match x % 100 {
                0 => us(3_000 + x % 20_000), // stall
                1..=5 => us(x % 900),
                _ => us(x % 40),
            };
            now = now.max(s.next_deadline()) + jitter;
            loop {
                match s.poll(now) {
                    Poll::Ready(t) => {
                        assert!(t.late_us >= 0.0 && t.late_us < 1000.0);
                        assert_eq!(t.deadline_index, t.tick + t.skipped_total);
                        assert_eq!(t.woke, now);
                        if let Some(prev) = last_tick {
                            assert_eq!(t.tick, prev + 1);
                        }
                        last_tick = Some(t.tick);
                        break;
                    }
                    Poll::Wait(d) => {
                        assert!(d > now);
                        assert_eq!(d, s.next_deadline());
                        now = d;
                    }
                }
            }
        }
        assert_eq!(s.ticks(), 5000);
        assert_eq!(s.next_index(), s.ticks() + s.skipped_total());
    }

    #[test]
    fn helpers() {
        assert_eq!(duration_div(us(14_999), MS), 14);
        assert_eq!(duration_div(us(15_000), MS), 15);
        assert_eq!(mul_duration(us(1_500), 3), us(4_500));
        assert_eq!(mul_duration(Duration::MAX, 2), Duration::MAX);
        assert_eq!(as_us(us(250)), 250.0);
    }

    #[test]
    #[should_panic(expected = "non-zero")]
    fn zero_period_panics() {
        let _ = DeadlineSchedule::new(Instant::now(), Duration::ZERO);
    }
}
