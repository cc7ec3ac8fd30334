//! Per-link counters and the delay histogram.
//!
//! Delays go into an `hdrhistogram` (constant memory, O(1) record, quantiles to
//! 3 significant digits, a well-kept port of the reference HdrHistogram), so a
//! long run costs no more memory than a short one.

use hdrhistogram::Histogram;
use std::fmt;

/// Highest delay the histogram resolves, ns (60 s); longer delays count as 60 s.
pub const DELAY_HISTOGRAM_MAX_NS: u64 = 60_000_000_000;

/// Why a packet was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DropReason {
    /// `loss [random] PCT [CORR]`.
    Random,
    /// `loss state ...` (4-state Markov model).
    State,
    /// `loss gemodel ...` (Gilbert-Elliott).
    GeModel,
    /// The queue held `limit` packets already.
    QueueLimit,
}

impl DropReason {
    /// The name used in logs and statistics (`random`, `state`, `gemodel`, `queue-limit`).
    pub fn name(self) -> &'static str {
        match self {
            DropReason::Random => "random",
            DropReason::State => "state",
            DropReason::GeModel => "gemodel",
            DropReason::QueueLimit => "queue-limit",
        }
    }
}

impl fmt::Display for DropReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Counters of one link since it was built.
#[derive(Clone, Debug)]
pub struct LinkStats {
    /// Packets offered to `enqueue` (originals, not duplicates).
    pub received: u64,
    /// Packets handed out by `poll` (duplicates included).
    pub sent: u64,
    /// Dropped by `loss random`.
    pub dropped_random: u64,
    /// Dropped by `loss state`.
    pub dropped_state: u64,
    /// Dropped by `loss gemodel`.
    pub dropped_gemodel: u64,
    /// Dropped because the queue was full (`limit`).
    pub dropped_queue_limit: u64,
    /// Extra copies made by `duplicate` (each is then sent or dropped on its own).
    pub duplicated: u64,
    /// Packets with one bit flipped by `corrupt`.
    pub corrupted: u64,
    /// Packets sent at once, ahead of the queue, by `reorder`.
    pub reordered: u64,
    /// Scheduled delay (due time minus arrival) of every sent packet, ns.
    pub delay_ns: Histogram<u64>,
}

impl Default for LinkStats {
    fn default() -> Self {
        LinkStats {
            received: 0,
            sent: 0,
            dropped_random: 0,
            dropped_state: 0,
            dropped_gemodel: 0,
            dropped_queue_limit: 0,
            duplicated: 0,
            corrupted: 0,
            reordered: 0,
            delay_ns: Histogram::new_with_bounds(1, DELAY_HISTOGRAM_MAX_NS, 3)
                .expect("constant histogram bounds are valid"),
        }
    }
}

impl LinkStats {
    /// All drops, whatever the reason.
    pub fn dropped(&self) -> u64 {
        self.dropped_random + self.dropped_state + self.dropped_gemodel + self.dropped_queue_limit
    }

    /// Drops for one reason.
    pub fn dropped_by(&self, reason: DropReason) -> u64 {
        match reason {
            DropReason::Random => self.dropped_random,
            DropReason::State => self.dropped_state,
            DropReason::GeModel => self.dropped_gemodel,
            DropReason::QueueLimit => self.dropped_queue_limit,
        }
    }

    pub(crate) fn count_drop(&mut self, reason: DropReason) {
        match reason {
            DropReason::Random => self.dropped_random += 1,
            DropReason::State => self.dropped_state += 1,
            DropReason::GeModel => self.dropped_gemodel += 1,
            DropReason::QueueLimit => self.dropped_queue_limit += 1,
        }
    }

    /// The delay at quantile `q` in `[0, 1]` of sent packets, ns (0 if none
    /// sent), to the histogram's 3 significant digits (the middle of its bucket).
    pub fn delay_quantile_ns(&self, q: f64) -> u64 {
        if self.delay_ns.is_empty() {
            0
        } else {
            let v = self.delay_ns.value_at_quantile(q.clamp(0.0, 1.0));
            self.delay_ns.median_equivalent(v)
        }
    }
}

impl fmt::Display for LinkStats {
    /// One line of `key=value` pairs; delays in µs.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let us = |q: f64| self.delay_quantile_ns(q) as f64 / 1000.0;
        write!(
            f,
            "received={} sent={} dropped={} dropped_random={} dropped_state={} dropped_gemodel={} \
             dropped_queue_limit={} duplicated={} corrupted={} reordered={} \
             delay_us_p50={:.1} delay_us_p90={:.1} delay_us_p99={:.1} delay_us_max={:.1}",
            self.received,
            self.sent,
            self.dropped(),
            self.dropped_random,
            self.dropped_state,
            self.dropped_gemodel,
            self.dropped_queue_limit,
            self.duplicated,
            self.corrupted,
            self.reordered,
            us(0.5),
            us(0.9),
            us(0.99),
            us(1.0),
        )
    }
}
