//! The adaptive spin margin: set from the sleep overshoot this machine shows, while
//! running (issue #13: the fixed 300 µs margin was tuned on one VM; on another of
//! the same kind the wake-up overshoot was far larger, p99 lateness 597 µs against
//! the busy spin's 5 µs).
//!
//! Sans-IO: [`SpinTuner::observe`] takes one overshoot (how much later than asked a
//! sleep returned) and [`SpinTuner::margin`] answers; the pacer feeds it from the
//! clock. Rule:
//!
//! * Overshoots go into a histogram of [`BUCKETS`] buckets spanning one period
//!   (an overshoot of a period or more lands in the last). Fixed size: no
//!   allocation per tick.
//! * The margin is the upper edge of the bucket holding the [`QUANTILE`] overshoot,
//!   plus [`GUARD`], at least [`MIN_MARGIN`] and never below the configured margin
//!   (the tuner adds spinning where the machine needs it, it does not remove it). When it reaches the period the pacer
//!   does not sleep at all (sleeping cannot meet the deadline on this machine).
//! * Every [`AGE_TICKS`] ticks all counts are halved, so the estimate follows the
//!   machine (a load that comes and goes) and old data ages out. With fewer than
//!   [`MIN_SAMPLES`] samples the configured margin applies: that is also how a
//!   pacer that went to pure spinning (and so stopped sampling sleeps) tries
//!   sleeping again after the data aged out, about 10 s later.
//!
//! * **Contention.** A longer spin helps only when the spin itself runs undisturbed
//!   (an idle vCPU whose wake-ups are slow: the machine). When the CPU is
//!   shared, the spinning thread is preempted mid-spin and a longer spin only burns
//!   its time slice: measured here under a load average of 5.8 on 2 cores, pure
//!   spinning missed 624 of 3000 ticks where the 300 µs margin missed 68. So each
//!   spin reports whether it saw a gap of [`PREEMPT_GAP`] or more between clock
//!   reads; when more than [`PREEMPT_FRACTION`] of recent spins did, the margin is
//!   held at or below the configured one.
//!
//! Rare huge overshoots (a 3-22 ms VM stall) are not chased: they are beyond the
//! quantile, and a busy spin is late on them too.

use std::time::Duration;

/// Histogram buckets over one period.
pub const BUCKETS: usize = 64;
/// The overshoot quantile the margin covers.
pub const QUANTILE: f64 = 0.999;
/// Added to the quantile's bucket edge.
pub const GUARD: Duration = Duration::from_micros(30);
/// The smallest margin the tuner sets.
pub const MIN_MARGIN: Duration = Duration::from_micros(50);
/// Ticks between halvings of the histogram.
pub const AGE_TICKS: u64 = 1024;
/// Fewer samples than this: the configured margin applies.
pub const MIN_SAMPLES: u32 = 256;
/// A gap this long between two clock reads of a spin means it was preempted.
pub const PREEMPT_GAP: Duration = Duration::from_micros(100);
/// Above this fraction of preempted spins the margin is not raised beyond the
/// configured one.
pub const PREEMPT_FRACTION: f64 = 0.01;

/// Histogram of sleep overshoots and the margin it implies ([module docs](self)).
#[derive(Debug, Clone)]
pub struct SpinTuner {
    period: Duration,
    fallback: Duration,
    counts: [u32; BUCKETS],
    total: u32,
    ticks: u64,
    margin: Duration,
    /// Spins seen and spins preempted (aged like the histogram).
    spins: u32,
    preempted: u32,
}

impl SpinTuner {
    /// A tuner for `period` that uses `fallback` until it has data.
    pub fn new(period: Duration, fallback: Duration) -> SpinTuner {
        SpinTuner {
            period,
            fallback,
            counts: [0; BUCKETS],
            total: 0,
            ticks: 0,
            margin: fallback,
            spins: 0,
            preempted: 0,
        }
    }

    /// The current spin margin (`>= period` means: do not sleep).
    pub fn margin(&self) -> Duration {
        self.margin
    }

    /// Samples in the histogram (after ageing).
    pub fn samples(&self) -> u32 {
        self.total
    }

    fn bucket_width(&self) -> Duration {
        self.period / BUCKETS as u32
    }

    /// One sleep returned `overshoot` later than asked.
    pub fn observe(&mut self, overshoot: Duration) {
        let w = self.bucket_width().as_nanos().max(1);
        let i = ((overshoot.as_nanos() / w) as usize).min(BUCKETS - 1);
        self.counts[i] = self.counts[i].saturating_add(1);
        self.total = self.total.saturating_add(1);
        self.recompute();
    }

    /// One spin ended; `preempted`: it saw a gap of [`PREEMPT_GAP`] or more.
    pub fn observe_spin(&mut self, preempted: bool) {
        self.spins = self.spins.saturating_add(1);
        self.preempted = self.preempted.saturating_add(preempted as u32);
    }

    /// Whether recent spins were preempted too often for a longer spin to help.
    pub fn contended(&self) -> bool {
        self.spins >= MIN_SAMPLES
            && f64::from(self.preempted) > PREEMPT_FRACTION * f64::from(self.spins)
    }

    /// One tick passed (slept or not): ages the histogram every [`AGE_TICKS`].
    pub fn tick(&mut self) {
        self.ticks += 1;
        if self.ticks.is_multiple_of(AGE_TICKS) {
            self.spins /= 2;
            self.preempted /= 2;
            self.total = 0;
            for c in &mut self.counts {
                *c /= 2;
                self.total += *c;
            }
            self.recompute();
        }
    }

    fn recompute(&mut self) {
        if self.total < MIN_SAMPLES {
            self.margin = self.fallback;
            return;
        }
        // Smallest bucket index whose cumulative count reaches the quantile.
        let need = (self.total as f64 * QUANTILE).ceil() as u32;
        let mut acc = 0u32;
        let mut idx = BUCKETS - 1;
        for (i, c) in self.counts.iter().enumerate() {
            acc += c;
            if acc >= need {
                idx = i;
                break;
            }
        }
        let edge = self.bucket_width() * (idx as u32 + 1);
        // Never below the configured margin: the tuner only adds spinning where this
        // machine's wake-ups need it. (Letting it shrink the margin on a quiet
        // spell made later load spikes late: real-time runs here held the VE force
        // on 470-1160 of 3000 ticks against 110-670 with the fixed margin.)
        let mut m = (edge + GUARD)
            .max(MIN_MARGIN)
            .max(self.fallback)
            .min(self.period);
        if self.contended() {
            m = m.min(self.fallback);
        }
        self.margin = m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: Duration = Duration::from_millis(1);
    const US: fn(u64) -> Duration = Duration::from_micros;

    #[test]
    fn small_overshoots_shrink_the_margin_large_ones_grow_it() {
        let mut t = SpinTuner::new(T, US(300));
        assert_eq!(t.margin(), US(300), "no data: the configured margin");
        for _ in 0..1000 {
            t.observe(US(20));
        }
        // 20 µs is in bucket 1 (15.625 µs wide): edge 31.25 µs + 30 µs guard, but
        // never below the configured 300 µs.
        assert_eq!(t.margin(), US(300));
        let mut small = SpinTuner::new(T, US(20));
        for _ in 0..1000 {
            small.observe(US(20));
        }
        assert!(small.margin() < US(100), "{:?}", small.margin());
        assert!(small.margin() >= MIN_MARGIN);
        let mut slow = SpinTuner::new(T, US(300));
        for i in 0..1000 {
            slow.observe(if i % 20 == 0 { US(600) } else { US(100) });
        }
        // 5 % of sleeps overshoot 600 µs: the 99.9 % margin covers them.
        assert!(slow.margin() > US(600), "{:?}", slow.margin());
    }

    #[test]
    fn overshoots_beyond_the_period_mean_pure_spinning_and_then_a_retry() {
        let mut t = SpinTuner::new(T, US(300));
        for _ in 0..500 {
            t.observe(US(5000));
            t.tick();
        }
        assert_eq!(t.margin(), T, "sleeping cannot meet the deadline: spin");
        // No more samples while spinning: the data ages out and sleeping is retried
        // with the configured margin.
        for _ in 0..(AGE_TICKS * 12) {
            t.tick();
        }
        assert_eq!(t.samples(), 0);
        assert_eq!(t.margin(), US(300));
    }

    #[test]
    fn a_preempted_spin_does_not_grow_the_margin() {
        let mut t = SpinTuner::new(T, US(300));
        for i in 0..1000 {
            t.observe_spin(i % 10 == 0); // 10 % of spins preempted
            t.observe(US(700));
        }
        assert!(t.contended());
        assert_eq!(
            t.margin(),
            US(300),
            "contended: not beyond the configured margin"
        );
        let mut idle = SpinTuner::new(T, US(300));
        for _ in 0..1000 {
            idle.observe_spin(false);
            idle.observe(US(700));
        }
        assert!(!idle.contended());
        assert!(idle.margin() > US(700));
    }

    #[test]
    fn rare_outliers_beyond_the_quantile_do_not_move_the_margin() {
        let mut t = SpinTuner::new(T, US(300));
        for i in 0..4000 {
            t.observe(if i == 1000 || i == 3000 {
                US(20_000)
            } else {
                US(10)
            });
        }
        assert_eq!(t.margin(), US(300), "{:?}", t.margin());
    }
}
