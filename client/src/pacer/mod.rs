//! Real-time tick pacer for the 1 kHz haptic control loop.
//!
//! The pacer runs on the loop's own dedicated `std::thread` (tokio timers
//! are millisecond-granular and unsuitable). Each tick has an **absolute**
//! deadline `origin + k * period` (`next += period`, never `now + period`, so
//! timing never drifts). Waiting is *sleep-then-spin*: `std::thread::sleep`
//! until `deadline - spin_margin`, then busy-spin on `Instant::now()` until
//! the deadline. On Linux the thread's timer slack is set to 1 ns, and
//! `SCHED_FIFO` and CPU pinning are applied if requested — each falling back
//! with a `tracing::warn!` when not permitted.
//!
//! # Overrun policy: skip
//!
//! If the loop falls a full period or more behind its pending deadline (a VM
//! stall of 3–22 ms, or a loop body that overran), the pacer does **not**
//! burst through the backlog. Every deadline that has already passed is
//! dropped and counted, the schedule is re-based to the next period
//! boundary after now, and the tick served there reports how many deadlines
//! were skipped ([`TickTiming::skipped`]) and how long the stall was
//! ([`TickTiming::stall_us`]). A tick less than one period late is served at
//! once, with its lateness reported and `missed` set if it is more than half
//! a period late. The exact rules, with a worked 15 ms example, are on
//! [`DeadlineSchedule`]; that type is pure arithmetic on instants passed in
//! by the caller, which is how the policy is unit-tested.
//!
//! Ticks carry two numbers so a recording shows stalls instead of hiding
//! them: [`TickTiming::tick`] counts loop iterations consecutively,
//! [`TickTiming::deadline_index`] says which period boundary was served
//! (`deadline_index == tick + skipped_total`).
//!
//! # Usage
//!
//! ```no_run
//! use client::pacer::{LatenessStats, Pacer, PacerConfig};
//! use std::time::Duration;
//!
//! let handle = std::thread::Builder::new()
//!     .name("haptic-1khz".into())
//!     .spawn(|| {
//!         // Create the pacer on the loop thread: RT settings apply to the
//!         // calling thread (and `Pacer` is deliberately not `Send`).
//!         let mut pacer = Pacer::new(PacerConfig {
//!             realtime_priority: Some(80),
//!             pin_core: Some(1),
//!             ..PacerConfig::default() // 1 ms period, 300 µs spin margin
//!         });
//!         let mut stats = LatenessStats::for_period(pacer.config().period);
//!         for _ in 0..10_000 {
//!             let t = pacer.wait_next();
//!             stats.record_tick(&t);
//!             // ... read device, compute force, write device, record
//!             // (t.tick, t.deadline_index, t.late_us, t.skipped) ...
//!         }
//!         stats.summary()
//!     })
//!     .unwrap();
//! println!("{}", handle.join().unwrap());
//! ```
//!
//! [`busy_spin_baseline`] paces the same deadlines with a pure spin loop and
//! gives the machine's floor for benchmarks to compare against.
//!
//! `SCHED_FIFO` note: a FIFO thread that spins can starve other threads on
//! its core; the kernel's RT throttling (`sched_rt_runtime_us`, 95 % by
//! default) is the backstop. Keep `spin_margin` well below `period`.

mod rt;
mod schedule;
mod stats;
pub mod tuner;

use std::marker::PhantomData;
use std::time::{Duration, Instant};

pub use rt::AppliedRt;
pub use schedule::{DeadlineSchedule, Poll, TickTiming};
pub use stats::{LatenessStats, LatenessSummary};

/// Configuration of a [`Pacer`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PacerConfig {
    /// Time between deadlines (1 ms for the 1 kHz loop). Must be non-zero.
    pub period: Duration,
    /// How long before each deadline the pacer stops sleeping and starts
    /// busy-spinning (default 300 µs). Larger values cost CPU but absorb
    /// more sleep wake-up jitter; `>= period` means pure spinning.
    pub spin_margin: Duration,
    /// `SCHED_FIFO` priority to request for the loop thread (1–99 on Linux;
    /// out-of-range values are clamped with a warning), or `None` to keep
    /// the default scheduler.
    pub realtime_priority: Option<i32>,
    /// CPU core (0-based) to pin the loop thread to, or `None` to leave the
    /// affinity unchanged.
    pub pin_core: Option<usize>,
    /// Absolute instant of deadline 0, or `None` to anchor the grid one period
    /// after the first [`Pacer::wait_next`] call. Two loops given the same origin
    /// run in phase (how both clients of a session align their ticks).
    pub origin: Option<Instant>,
    /// Adapt the spin margin to the sleep overshoot measured while running
    /// ([`tuner`]); `spin_margin` is then only the starting value. Default on.
    pub adaptive: bool,
}

impl PacerConfig {
    /// Default spin margin: 300 µs. Measured on this VM (`hapticnet bench --quick
    /// --only rt`, idle machine, 3 runs each): with 200 µs the sleep overshot the
    /// margin on ~1 % of ticks (lateness p99 6 µs against the busy spin's 1 µs); with
    /// 300 µs p99 was 1-2 µs, with 350 and 500 µs no better. The cost is the spin:
    /// ~30 % of one core per client at 1 kHz.
    pub const DEFAULT_SPIN_MARGIN: Duration = Duration::from_micros(300);

    /// Default configuration with the given `period`: a spin margin of 300 µs, or
    /// 30 % of the period if that is less (the margin must stay well below the
    /// period); no RT priority, no pinning.
    pub fn with_period(period: Duration) -> Self {
        Self {
            period,
            spin_margin: Self::DEFAULT_SPIN_MARGIN.min(period * 3 / 10),
            ..Self::default()
        }
    }
}

impl Default for PacerConfig {
    /// 1 ms period (1 kHz), 300 µs starting spin margin, adaptive, no RT priority,
    /// no pinning.
    fn default() -> Self {
        Self {
            period: Duration::from_millis(1),
            spin_margin: Self::DEFAULT_SPIN_MARGIN,
            realtime_priority: None,
            pin_core: None,
            origin: None,
            adaptive: true,
        }
    }
}

/// Tick pacer for one loop thread. See the [module docs](self) for the
/// timing model and overrun policy.
///
/// Not `Send`: it must be created on the thread it paces, because the RT
/// settings applied by [`Pacer::new`] belong to that thread.
///
/// ```compile_fail
/// fn assert_send<T: Send>() {}
/// assert_send::<client::pacer::Pacer>();
/// ```
#[derive(Debug)]
pub struct Pacer {
    cfg: PacerConfig,
    applied: AppliedRt,
    /// Anchored on the first `wait_next` call.
    schedule: Option<DeadlineSchedule>,
    /// The adaptive spin margin (used when `cfg.adaptive`).
    tuner: tuner::SpinTuner,
    _not_send: PhantomData<*const ()>,
}

impl Pacer {
    /// Creates a pacer for the calling thread and applies the requested RT
    /// settings to it. Never fails: a setting that cannot be applied (e.g.
    /// `EPERM` without `CAP_SYS_NICE`) is logged with `tracing::warn!`,
    /// recorded in [`applied`](Self::applied), and skipped.
    ///
    /// The deadline grid is anchored at the first
    /// [`wait_next`](Self::wait_next) call, so setup work between `new` and
    /// the loop does not count as a stall.
    ///
    /// # Panics
    /// If `cfg.period` is zero.
    pub fn new(cfg: PacerConfig) -> Pacer {
        assert!(!cfg.period.is_zero(), "pacer period must be non-zero");
        let applied = rt::apply(cfg.realtime_priority, cfg.pin_core);
        for w in &applied.warnings {
            tracing::warn!("{w}");
        }
        tracing::debug!(
            period_us = cfg.period.as_secs_f64() * 1e6,
            spin_margin_us = cfg.spin_margin.as_secs_f64() * 1e6,
            fifo = applied.fifo,
            pinned = ?applied.pinned,
            "pacer ready"
        );
        Pacer {
            tuner: tuner::SpinTuner::new(cfg.period, cfg.spin_margin),
            cfg,
            applied,
            schedule: None,
            _not_send: PhantomData,
        }
    }

    /// Blocks until the next absolute deadline and returns its timing.
    ///
    /// The first call anchors the grid: its deadline is one period after the
    /// call. Later calls target the following boundary; if that is already a
    /// full period or more in the past, the skip policy applies (module
    /// docs). Sleeps until `deadline - spin_margin`, then spins. Does not
    /// allocate, log or format.
    pub fn wait_next(&mut self) -> TickTiming {
        let mut now = Instant::now();
        let period = self.cfg.period;
        let schedule = self.schedule.get_or_insert_with(|| {
            DeadlineSchedule::new(self.cfg.origin.unwrap_or(now + period), period)
        });
        loop {
            match schedule.poll(now) {
                Poll::Ready(timing) => {
                    self.tuner.tick();
                    return timing;
                }
                Poll::Wait(deadline) => {
                    let margin = if self.cfg.adaptive {
                        self.tuner.margin()
                    } else {
                        self.cfg.spin_margin
                    };
                    let w = sleep_then_spin(deadline, margin);
                    if self.cfg.adaptive {
                        if let Some(o) = w.overshoot {
                            self.tuner.observe(o);
                        }
                        if let Some(gap) = w.spin_gap {
                            self.tuner.observe_spin(gap >= tuner::PREEMPT_GAP);
                        }
                    }
                    now = w.woke;
                }
            }
        }
    }

    /// The spin margin the next wait uses (the adaptive one, or the configured).
    pub fn spin_margin(&self) -> Duration {
        if self.cfg.adaptive {
            self.tuner.margin()
        } else {
            self.cfg.spin_margin
        }
    }

    /// The RT settings that actually took effect in [`new`](Self::new).
    pub fn applied(&self) -> &AppliedRt {
        &self.applied
    }

    /// The configuration this pacer was created with.
    pub fn config(&self) -> &PacerConfig {
        &self.cfg
    }

    /// The deadline schedule (counters, pending deadline), or `None` before
    /// the first [`wait_next`](Self::wait_next).
    pub fn schedule(&self) -> Option<&DeadlineSchedule> {
        self.schedule.as_ref()
    }
}

/// What one [`sleep_then_spin`] saw.
#[derive(Debug, Clone, Copy)]
struct Waited {
    /// The clock reading that first reached the deadline (or the entry time if
    /// the deadline had already passed).
    woke: Instant,
    /// If it slept: how much later than asked the sleep returned.
    overshoot: Option<Duration>,
    /// If it spun: the longest gap between two clock reads of the spin.
    spin_gap: Option<Duration>,
}

/// Sleeps until `deadline - spin_margin`, then spins until `deadline`.
fn sleep_then_spin(deadline: Instant, spin_margin: Duration) -> Waited {
    let mut now = Instant::now();
    let mut overshoot = None;
    if let Some(wake) = deadline.checked_sub(spin_margin) {
        if wake > now {
            std::thread::sleep(wake - now);
            now = Instant::now();
            overshoot = Some(now.saturating_duration_since(wake));
        }
    }
    let mut spin_gap = None;
    while now < deadline {
        std::hint::spin_loop();
        let t = Instant::now();
        let gap = t.saturating_duration_since(now);
        spin_gap = Some(spin_gap.map_or(gap, |g: Duration| g.max(gap)));
        now = t;
    }
    Waited {
        woke: now,
        overshoot,
        spin_gap,
    }
}

/// Paces `ticks` deadlines `period` apart with a pure busy-spin loop on the
/// calling thread (no sleeping, same skip policy as [`Pacer`]) and returns
/// their lateness. This is the machine's floor: benchmarks compare
/// [`Pacer`] against it. Burns one core for `ticks * period`.
///
/// The returned stats hold exactly `ticks` samples; the miss threshold is
/// `period / 2`.
///
/// # Panics
/// If `period` is zero.
pub fn busy_spin_baseline(period: Duration, ticks: u64) -> LatenessStats {
    let mut stats = LatenessStats::for_period(period);
    let start = Instant::now();
    let mut schedule = DeadlineSchedule::new(start + period, period);
    let mut now = start;
    while stats.count() < ticks {
        if let Poll::Ready(timing) = schedule.poll(now) {
            stats.record_tick(&timing);
        }
        std::hint::spin_loop();
        now = Instant::now();
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config() {
        let c = PacerConfig::default();
        assert_eq!(c.period, Duration::from_millis(1));
        assert_eq!(c.spin_margin, Duration::from_micros(300));
        assert_eq!((c.realtime_priority, c.pin_core), (None, None));
        let c = PacerConfig::with_period(Duration::from_millis(10));
        assert_eq!(c.spin_margin, PacerConfig::DEFAULT_SPIN_MARGIN);
        let c = PacerConfig::with_period(Duration::from_micros(500));
        assert_eq!(c.period, Duration::from_micros(500));
        assert_eq!(c.spin_margin, Duration::from_micros(150));
    }

    /// Smoke test of the real clock path. No timing assertions: only the
    /// structural invariants that hold however noisy the machine is.
    #[test]
    fn smoke_real_pacer_twenty_ticks() {
        std::thread::spawn(|| {
            let mut pacer = Pacer::new(PacerConfig::default());
            assert!(pacer.schedule().is_none());
            assert!(!pacer.applied().fifo);
            let mut prev: Option<TickTiming> = None;
            for i in 0..20u64 {
                let t = pacer.wait_next();
                assert_eq!(t.tick, i);
                assert!(t.late_us >= 0.0);
                assert!(t.woke >= t.deadline);
                assert_eq!(t.deadline_index, t.tick + t.skipped_total);
                if let Some(p) = prev {
                    assert!(t.deadline > p.deadline);
                    assert!(t.deadline_index > p.deadline_index);
                }
                prev = Some(t);
            }
            assert_eq!(pacer.schedule().map(DeadlineSchedule::ticks), Some(20));
        })
        .join()
        .unwrap();
    }

    #[test]
    fn smoke_baseline_counts_ticks() {
        let stats = busy_spin_baseline(Duration::from_millis(1), 20);
        assert_eq!(stats.count(), 20);
        assert!(stats.max_us() >= 0.0);
        assert!(stats.missed() >= stats.skipped());
    }

    #[test]
    fn sleep_then_spin_never_returns_early() {
        let deadline = Instant::now() + Duration::from_micros(300);
        assert!(sleep_then_spin(deadline, Duration::from_micros(200)).woke >= deadline);
        // Already-passed deadline and a margin larger than the clock's age.
        let past = Instant::now();
        let w = sleep_then_spin(past, Duration::from_secs(1_000_000));
        assert!(w.woke >= past);
        assert_eq!(w.overshoot, None, "no sleep, no overshoot sample");
    }
}
