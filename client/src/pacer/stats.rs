//! Allocation-free lateness histogram, on the `hdrhistogram` crate (already linked
//! for the netem proxy's delay quantiles). Session 5 replaced a home-made
//! fixed-bucket histogram (1 µs buckets to 1 ms, 100 µs buckets to 100 ms, one
//! overflow bucket) with it: the same 1 µs resolution below 2 ms, 3 significant
//! digits above (8 µs at 15 ms where the old buckets were 100 µs wide), and no
//! overflow bucket below 100 s. The only allocation is the counts array, made once in
//! [`LatenessStats::new`]; recording never resizes it (bounds fixed, values beyond
//! them saturate, while `max_us` stays exact).

use std::fmt;
use std::time::Duration;

use hdrhistogram::Histogram;

use super::schedule::{as_us, TickTiming};

/// Largest lateness the histogram resolves, µs (100 s); larger ones are counted at
/// this value (their exact size is still in `max_us` and `mean_us`).
const HIGHEST_US: u64 = 100_000_000;
/// Significant digits of the histogram: values below 2048 µs are exact to 1 µs.
const SIGFIG: u8 = 3;

/// Histogram of per-tick lateness, in µs, with miss/skip counters.
///
/// Samples are recorded as whole µs (`floor`) into an `hdrhistogram` with 3
/// significant digits up to 100 s. Recording is O(1) and never allocates; the
/// counts array (~130 KiB) is allocated once at construction.
///
/// Percentiles use the nearest-rank rule and report the **exclusive upper edge**
/// of the histogram bucket holding that sample, clamped to the largest value
/// recorded — a bound at most one bucket width above the true value: 1 µs below
/// 2048 µs, 0.1 % above.
#[derive(Debug, Clone)]
pub struct LatenessStats {
    hist: Histogram<u64>,
    count: u64,
    sum_us: f64,
    max_us: f64,
    miss_threshold_us: f64,
    missed: u64,
    skipped: u64,
    max_stall_us: f64,
}

impl LatenessStats {
    /// Creates an empty histogram. Samples passed to [`record`](Self::record)
    /// count as missed when they exceed `miss_threshold`.
    pub fn new(miss_threshold: Duration) -> Self {
        Self {
            hist: Histogram::new_with_bounds(1, HIGHEST_US, SIGFIG)
                .expect("constant bounds 1..1e8 with 3 digits are valid"),
            count: 0,
            sum_us: 0.0,
            max_us: 0.0,
            miss_threshold_us: as_us(miss_threshold),
            missed: 0,
            skipped: 0,
            max_stall_us: 0.0,
        }
    }

    /// Creates an empty histogram whose miss threshold is `period / 2`, the
    /// same rule the pacer uses for [`TickTiming::missed`].
    pub fn for_period(period: Duration) -> Self {
        Self::new(period / 2)
    }

    /// Records one served tick: its `late_us` goes into the histogram, its
    /// `missed` flag and `skipped` deadlines into the miss counters, and its
    /// `stall_us` into the largest-stall tracker. No allocation.
    pub fn record_tick(&mut self, t: &TickTiming) {
        self.add_sample(t.late_us);
        self.missed += u64::from(t.missed) + t.skipped;
        self.skipped += t.skipped;
        self.max_stall_us = self.max_stall_us.max(t.stall_us);
    }

    /// Records one lateness sample in µs (negative or NaN values are
    /// recorded as 0). Counts a miss if it exceeds the miss threshold and
    /// updates the largest stall. No allocation.
    pub fn record(&mut self, late_us: f64) {
        let v = self.add_sample(late_us);
        if v > self.miss_threshold_us {
            self.missed += 1;
        }
        self.max_stall_us = self.max_stall_us.max(v);
    }

    fn add_sample(&mut self, late_us: f64) -> f64 {
        // `max` also maps NaN to 0.
        let v = late_us.max(0.0);
        // Float→int casts saturate; `saturating_record` clamps to the bounds.
        self.hist.saturating_record(v as u64);
        self.count += 1;
        self.sum_us += v;
        self.max_us = self.max_us.max(v);
        v
    }

    /// Adds all samples and counters of `other` into `self` (the miss
    /// threshold of `self` is kept).
    pub fn merge(&mut self, other: &LatenessStats) {
        // Same bounds on both sides (every instance is made by `new`), so `add`
        // cannot run out of range; a failure would leave `self` unchanged.
        if self.hist.add(&other.hist).is_err() {
            return;
        }
        self.count += other.count;
        self.sum_us += other.sum_us;
        self.max_us = self.max_us.max(other.max_us);
        self.missed += other.missed;
        self.skipped += other.skipped;
        self.max_stall_us = self.max_stall_us.max(other.max_stall_us);
    }

    /// Clears all samples and counters, keeping the allocation.
    pub fn reset(&mut self) {
        self.hist.reset();
        self.count = 0;
        self.sum_us = 0.0;
        self.max_us = 0.0;
        self.missed = 0;
        self.skipped = 0;
        self.max_stall_us = 0.0;
    }

    /// Number of samples (served ticks) recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Missed deadlines, in ticks: samples over the threshold (or flagged
    /// `missed`) plus skipped deadlines.
    pub fn missed(&self) -> u64 {
        self.missed
    }

    /// Skipped deadlines, in ticks (from [`record_tick`](Self::record_tick)).
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// Fraction of deadlines missed, `missed / (count + skipped)`, in
    /// `[0, 1]`; 0 when nothing was recorded.
    pub fn miss_rate(&self) -> f64 {
        let deadlines = self.count + self.skipped;
        if deadlines == 0 {
            0.0
        } else {
            self.missed as f64 / deadlines as f64
        }
    }

    /// Mean lateness in µs (exact, not bucketed); 0 when empty.
    pub fn mean_us(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum_us / self.count as f64
        }
    }

    /// Largest lateness recorded, in µs (exact); 0 when empty.
    pub fn max_us(&self) -> f64 {
        self.max_us
    }

    /// Largest stall recorded, in µs (see [`TickTiming::stall_us`]); 0 when
    /// empty.
    pub fn max_stall_us(&self) -> f64 {
        self.max_stall_us
    }

    /// Lateness at quantile `q` (a fraction, e.g. `0.99`; clamped to
    /// `[0, 1]`), in µs, per the rule in the type docs; 0 when empty.
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let q = if q.is_nan() { 0.0 } else { q.clamp(0.0, 1.0) };
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        // Nearest rank over the histogram's buckets (its own `value_at_quantile`
        // rounds the rank differently near 0 and 1).
        let mut seen = 0u64;
        for v in self.hist.iter_recorded() {
            seen += v.count_since_last_iteration();
            if seen >= rank {
                let edge = self.hist.highest_equivalent(v.value_iterated_to()) + 1;
                return (edge as f64).min(self.max_us);
            }
        }
        self.max_us
    }

    /// Median lateness, in µs.
    pub fn p50_us(&self) -> f64 {
        self.quantile_us(0.50)
    }

    /// 99th-percentile lateness, in µs.
    pub fn p99_us(&self) -> f64 {
        self.quantile_us(0.99)
    }

    /// 99.9th-percentile lateness, in µs.
    pub fn p999_us(&self) -> f64 {
        self.quantile_us(0.999)
    }

    /// Snapshot of the headline numbers.
    pub fn summary(&self) -> LatenessSummary {
        LatenessSummary {
            count: self.count,
            mean_us: self.mean_us(),
            p50_us: self.p50_us(),
            p99_us: self.p99_us(),
            p999_us: self.p999_us(),
            max_us: self.max_us,
            missed: self.missed,
            skipped: self.skipped,
            max_stall_us: self.max_stall_us,
        }
    }
}

/// Headline numbers of a [`LatenessStats`]; all `*_us` fields in µs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatenessSummary {
    /// Samples (served ticks).
    pub count: u64,
    /// Mean lateness, µs.
    pub mean_us: f64,
    /// Median lateness, µs.
    pub p50_us: f64,
    /// 99th-percentile lateness, µs.
    pub p99_us: f64,
    /// 99.9th-percentile lateness, µs.
    pub p999_us: f64,
    /// Largest lateness, µs.
    pub max_us: f64,
    /// Missed deadlines (late > threshold, plus skipped), ticks.
    pub missed: u64,
    /// Skipped deadlines, ticks.
    pub skipped: u64,
    /// Largest stall, µs.
    pub max_stall_us: f64,
}

impl fmt::Display for LatenessSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "n={} mean={:.1}us p50={:.1}us p99={:.1}us p99.9={:.1}us max={:.1}us \
             missed={} skipped={} max_stall={:.1}us",
            self.count,
            self.mean_us,
            self.p50_us,
            self.p99_us,
            self.p999_us,
            self.max_us,
            self.missed,
            self.skipped,
            self.max_stall_us
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    fn stats() -> LatenessStats {
        LatenessStats::for_period(Duration::from_millis(1))
    }

    #[test]
    fn empty_is_all_zero() {
        let s = stats();
        let sum = s.summary();
        assert_eq!(sum.count, 0);
        assert_eq!(
            (sum.mean_us, sum.p50_us, sum.p999_us, sum.max_us),
            (0.0, 0.0, 0.0, 0.0)
        );
        assert_eq!(s.miss_rate(), 0.0);
    }

    #[test]
    fn resolution_is_1_us_below_2048_and_0p1_percent_above() {
        for v in [0.0, 0.99, 999.9, 1000.0, 1099.0, 2047.0] {
            let mut s = stats();
            s.record(v);
            s.record(1e7); // so the clamp to the max does not hide the edge
            assert_eq!(s.quantile_us(0.5), v.floor() + 1.0, "{v}");
        }
        for v in [2048.0, 15_000.0, 99_999.0, 1e6, 9.9e7] {
            let mut s = stats();
            s.record(v);
            s.record(1e8);
            let edge = s.quantile_us(0.5);
            assert!(edge > v && edge <= v * 1.001 + 1.0, "{v}: {edge}");
        }
    }

    #[test]
    fn percentiles_of_uniform_integers() {
        let mut s = stats();
        // 1..=1000 µs, shuffled order must not matter.
        for i in (1..=1000).rev() {
            s.record(i as f64);
        }
        assert_eq!(s.count(), 1000);
        // Nearest rank: p50 → 500th sample = 500 µs, in bucket [500, 501).
        assert_eq!(s.p50_us(), 501.0);
        // p99 → 990th = 990 µs → bucket [990, 991).
        assert_eq!(s.p99_us(), 991.0);
        // p99.9 → 999th = 999 µs → bucket [999, 1000).
        assert_eq!(s.p999_us(), 1000.0);
        // 1000 µs is in the coarse bucket [1000, 1100) but clamped to max.
        assert_eq!(s.quantile_us(1.0), 1000.0);
        assert_eq!(s.max_us(), 1000.0);
        assert!((s.mean_us() - 500.5).abs() < 1e-9);
        // Threshold 500 µs: 501..=1000 are misses.
        assert_eq!(s.missed(), 500);
        assert_eq!(s.quantile_us(0.0), 2.0, "q=0 is the first sample's bucket");
    }

    #[test]
    fn tail_is_visible() {
        let mut s = stats();
        for _ in 0..9_990 {
            s.record(3.2);
        }
        for _ in 0..9 {
            s.record(15_000.0); // VM stalls
        }
        s.record(22_000.0);
        assert_eq!(s.p50_us(), 4.0);
        assert_eq!(s.p99_us(), 4.0);
        // p99.9 → rank 9990 is still a 3.2 µs sample.
        assert_eq!(s.p999_us(), 4.0);
        // 15 000 µs lies in an 8 µs wide bucket [15 000, 15 008) (the old
        // fixed buckets were 100 µs wide there: 15 100).
        assert_eq!(s.quantile_us(0.9991), 15_008.0);
        assert_eq!(s.max_us(), 22_000.0);
        assert_eq!(s.missed(), 10);
        assert_eq!(s.max_stall_us(), 22_000.0);
    }

    #[test]
    fn all_equal_samples_clamp_to_max() {
        let mut s = stats();
        for _ in 0..100 {
            s.record(10.3);
        }
        assert_eq!(s.p50_us(), 10.3);
        assert_eq!(s.p999_us(), 10.3);
    }

    #[test]
    fn overflow_and_bad_values() {
        let mut s = stats();
        s.record(-5.0);
        s.record(f64::NAN);
        s.record(250_000.0);
        assert_eq!(s.count(), 3);
        assert_eq!(s.quantile_us(0.5), 1.0);
        assert_eq!(s.quantile_us(1.0), 250_000.0);
        assert_eq!(s.max_us(), 250_000.0);
        assert_eq!(s.quantile_us(f64::NAN), 1.0);
    }

    #[test]
    fn record_tick_counts_skips_as_misses() {
        let now = Instant::now();
        let mut s = stats();
        let base = TickTiming {
            tick: 0,
            deadline_index: 0,
            deadline: now,
            woke: now,
            late_us: 5.0,
            missed: false,
            skipped: 0,
            stall_us: 5.0,
            missed_total: 0,
            skipped_total: 0,
            max_stall_us: 5.0,
        };
        s.record_tick(&base);
        s.record_tick(&TickTiming {
            late_us: 700.0,
            missed: true,
            stall_us: 700.0,
            ..base
        });
        s.record_tick(&TickTiming {
            late_us: 8.0,
            skipped: 15,
            stall_us: 14_200.0,
            ..base
        });
        assert_eq!(s.count(), 3);
        assert_eq!(s.skipped(), 15);
        assert_eq!(s.missed(), 16);
        assert_eq!(s.max_stall_us(), 14_200.0);
        assert_eq!(s.max_us(), 700.0);
        assert!((s.miss_rate() - 16.0 / 18.0).abs() < 1e-12);
    }

    #[test]
    fn merge_and_reset() {
        let mut a = stats();
        let mut b = stats();
        for i in 0..10 {
            a.record(i as f64);
            b.record(100.0 + i as f64);
        }
        a.merge(&b);
        assert_eq!(a.count(), 20);
        assert_eq!(a.p50_us(), 10.0);
        assert_eq!(a.max_us(), 109.0);
        a.reset();
        assert_eq!(a.summary(), stats().summary());
        let text = b.summary().to_string();
        assert!(text.starts_with("n=10 "), "{text}");
    }
}
