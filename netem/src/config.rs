//! The parameters of one impaired link, as typed values.
//!
//! Every field mirrors a `tc-netem` option; [`NetemConfig`]'s `Display` prints
//! the canonical netem syntax back, and [`NetemConfig::parse`] (in
//! [`crate::parse`]) reads it.

use std::fmt;

/// netem's (and iproute2's) default queue limit, packets.
pub const DEFAULT_LIMIT_PACKETS: u32 = 1000;

/// Default period of one `tick` for times given in ticks, ns: 1 ms, hapticnet's
/// loop period T.
pub const DEFAULT_TICK_NS: u64 = 1_000_000;

/// The largest jitter netem accepts, ns: the kernel caps `jitter` to `INT_MAX`
/// ns (about 2.147 s) because `tabledist()` takes it as an `s32`.
pub const MAX_JITTER_NS: u64 = i32::MAX as u64;

/// A probability scaled as netem scales it: `0` is never, `u32::MAX` always.
///
/// iproute2 turns "25%" into `rint(0.25 * 0xffffffff)` and the kernel compares
/// that with a (correlated) random `u32`; keeping the same integer keeps the same
/// decisions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Percent(pub u32);

impl Percent {
    /// Never (0 %).
    pub const ZERO: Percent = Percent(0);
    /// Always (100 %).
    pub const ALWAYS: Percent = Percent(u32::MAX);

    /// From a fraction in `[0, 1]`, rounded as iproute2's `set_percent`
    /// (`rint(fraction * 0xffffffff)`, ties to even). `None` outside `[0, 1]` or NaN.
    pub fn from_fraction(fraction: f64) -> Option<Percent> {
        if !(0.0..=1.0).contains(&fraction) {
            return None;
        }
        let v = (fraction * f64::from(u32::MAX)).round_ties_even();
        Some(Percent(v as u32))
    }

    /// From a percentage in `[0, 100]` ("25" for 25 %). `None` outside the range.
    pub fn from_percent(percent: f64) -> Option<Percent> {
        Percent::from_fraction(percent / 100.0)
    }

    /// This probability as a fraction in `[0, 1]`.
    pub fn fraction(self) -> f64 {
        f64::from(self.0) / f64::from(u32::MAX)
    }

    /// True for 0 %.
    pub fn is_zero(self) -> bool {
        self.0 == 0
    }
}

impl fmt::Display for Percent {
    /// The shortest decimal percentage that parses back to the same value, with `%`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let pct = self.fraction() * 100.0;
        for prec in 0..=17usize {
            let s = format!("{pct:.prec$}");
            let s = trim_decimal(&s);
            if s.parse::<f64>().ok().and_then(Percent::from_percent) == Some(*self) {
                return write!(f, "{s}%");
            }
        }
        write!(f, "{pct}%")
    }
}

/// "1.500" -> "1.5", "2.000" -> "2".
fn trim_decimal(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// A probability with netem's correlation (`PCT [CORR]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Chance {
    /// How often the event happens.
    pub probability: Percent,
    /// Correlation with the previous random value (netem's `get_crandom`).
    pub correlation: Percent,
}

impl Chance {
    /// An uncorrelated chance.
    pub fn new(probability: Percent) -> Chance {
        Chance {
            probability,
            correlation: Percent::ZERO,
        }
    }

    /// Writes `PCT [CORR]`.
    fn write(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.probability)?;
        if !self.correlation.is_zero() {
            write!(f, " {}", self.correlation)?;
        }
        Ok(())
    }
}

/// A duration as written: nanoseconds, or a count of ticks resolved with
/// [`NetemConfig::tick_ns`] when the link is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TimeSpec {
    /// A fixed duration, ns.
    Nanos(u64),
    /// A number of tick periods.
    Ticks(u64),
}

impl Default for TimeSpec {
    fn default() -> Self {
        TimeSpec::Nanos(0)
    }
}

impl TimeSpec {
    /// This duration in ns for a tick period of `tick_ns` (saturating).
    pub fn to_ns(self, tick_ns: u64) -> u64 {
        match self {
            TimeSpec::Nanos(n) => n,
            TimeSpec::Ticks(t) => t.saturating_mul(tick_ns),
        }
    }

    /// True for a zero duration (whatever the tick period).
    pub fn is_zero(self) -> bool {
        matches!(self, TimeSpec::Nanos(0) | TimeSpec::Ticks(0))
    }
}

impl fmt::Display for TimeSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            TimeSpec::Nanos(ns) => write!(f, "{}", format_ns(ns)),
            TimeSpec::Ticks(t) => write!(f, "{t}ticks"),
        }
    }
}

/// Formats a duration in ns exactly, in the largest unit it reaches
/// (`1.5ms`, `250us`, `2s`, `40ns`, `0ms`).
pub fn format_ns(ns: u64) -> String {
    if ns == 0 {
        return "0ms".into();
    }
    let (unit, scale) = if ns >= 1_000_000_000 {
        ("s", 1_000_000_000u64)
    } else if ns >= 1_000_000 {
        ("ms", 1_000_000)
    } else if ns >= 1_000 {
        ("us", 1_000)
    } else {
        ("ns", 1)
    };
    let int = ns / scale;
    let frac = ns % scale;
    if frac == 0 {
        format!("{int}{unit}")
    } else {
        let width = scale.ilog10() as usize;
        let digits = format!("{frac:0width$}");
        format!("{int}.{}{unit}", digits.trim_end_matches('0'))
    }
}

/// The shape of the jitter around the mean delay.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Distribution {
    /// Uniform in `[delay - jitter, delay + jitter)`: netem's default, no table.
    #[default]
    Uniform,
    /// netem's `normal` table (sigma = jitter).
    Normal,
    /// netem's `pareto` table (alpha = 3, shifted to mean 0).
    Pareto,
    /// netem's `paretonormal` table (0.25 normal + 0.75 pareto).
    ParetoNormal,
}

impl Distribution {
    /// The netem name (`uniform`, `normal`, `pareto`, `paretonormal`).
    pub fn name(self) -> &'static str {
        match self {
            Distribution::Uniform => "uniform",
            Distribution::Normal => "normal",
            Distribution::Pareto => "pareto",
            Distribution::ParetoNormal => "paretonormal",
        }
    }

    /// The distribution with this netem name.
    pub fn from_name(name: &str) -> Option<Distribution> {
        Some(match name {
            "uniform" => Distribution::Uniform,
            "normal" => Distribution::Normal,
            "pareto" => Distribution::Pareto,
            "paretonormal" => Distribution::ParetoNormal,
            _ => return None,
        })
    }
}

impl fmt::Display for Distribution {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// `delay TIME [JITTER [CORRELATION]] [distribution NAME]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Delay {
    /// Mean added delay (netem's `latency`).
    pub latency: TimeSpec,
    /// Jitter: half-width (uniform) or sigma (tables) of the random part.
    pub jitter: TimeSpec,
    /// Correlation of successive jitter samples.
    pub correlation: Percent,
    /// Shape of the jitter.
    pub distribution: Distribution,
}

/// Which loss generator (`loss random|state|gemodel`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Loss {
    /// `loss [random] PCT [CORR]`: independent (or correlated) drops.
    Random(Chance),
    /// `loss state P13 P31 P32 P23 P14`: netem's 4-state Markov model (GI model).
    State {
        /// Gap (good, state 1) to burst loss (state 3).
        p13: Percent,
        /// Burst loss (3) back to gap (1).
        p31: Percent,
        /// Burst loss (3) to burst reception (2).
        p32: Percent,
        /// Burst reception (2) to burst loss (3).
        p23: Percent,
        /// Gap (1) to isolated loss (4).
        p14: Percent,
    },
    /// `loss gemodel P R 1-H 1-K`: Gilbert-Elliott.
    GeModel {
        /// Good to bad transition probability.
        p: Percent,
        /// Bad to good transition probability.
        r: Percent,
        /// Loss probability in the bad state (`1-h`).
        one_minus_h: Percent,
        /// Loss probability in the good state (`1-k`).
        one_minus_k: Percent,
    },
}

/// `reorder PCT [CORR] [gap N]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Reorder {
    /// Probability that an eligible packet is sent at once (undelayed).
    pub chance: Chance,
    /// Every packet after the first `gap - 1` delayed ones is eligible (>= 1).
    pub gap: u32,
}

/// `rate RATE [PACKETOVERHEAD [CELLSIZE [CELLOVERHEAD]]]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rate {
    /// Link rate, bytes per second (the kernel's unit; tc's `1mbit` is 125000).
    pub bytes_per_s: u64,
    /// Bytes added to (or, negative, removed from) each packet's length.
    pub packet_overhead_bytes: i32,
    /// Link-layer cell size, bytes (0 = no cells).
    pub cell_size_bytes: u32,
    /// Bytes added to each cell.
    pub cell_overhead_bytes: i32,
}

impl Rate {
    /// A rate in bits per second, no overheads.
    pub fn from_bits_per_s(bits_per_s: u64) -> Rate {
        Rate {
            bytes_per_s: bits_per_s / 8,
            packet_overhead_bytes: 0,
            cell_size_bytes: 0,
            cell_overhead_bytes: 0,
        }
    }

    /// Serialisation time of a packet of `len_bytes` at this rate, ns, as the
    /// kernel's `packet_time_ns()` computes it (0 for a zero rate).
    pub fn packet_time_ns(&self, len_bytes: usize) -> u64 {
        if self.bytes_per_s == 0 {
            return 0;
        }
        let mut len = (len_bytes as i64).saturating_add(i64::from(self.packet_overhead_bytes));
        if self.cell_size_bytes > 0 {
            let cell = i64::from(self.cell_size_bytes);
            let cells = if len > 0 { (len + cell - 1) / cell } else { 0 };
            len = cells.saturating_mul(cell + i64::from(self.cell_overhead_bytes));
        }
        let len = len.max(0) as u128;
        (len * 1_000_000_000 / u128::from(self.bytes_per_s)).min(u128::from(u64::MAX)) as u64
    }
}

impl fmt::Display for Rate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let bits = u128::from(self.bytes_per_s) * 8;
        let (unit, scale) = [
            ("tbit", 1_000_000_000_000u128),
            ("gbit", 1_000_000_000),
            ("mbit", 1_000_000),
            ("kbit", 1_000),
        ]
        .into_iter()
        .find(|(_, s)| bits >= *s && bits % s == 0)
        .unwrap_or(("bit", 1));
        write!(f, "{}{unit}", bits / scale)?;
        let cells = self.cell_size_bytes != 0 || self.cell_overhead_bytes != 0;
        if self.packet_overhead_bytes != 0 || cells {
            write!(f, " {}", self.packet_overhead_bytes)?;
        }
        if cells {
            write!(f, " {}", self.cell_size_bytes)?;
            if self.cell_overhead_bytes != 0 {
                write!(f, " {}", self.cell_overhead_bytes)?;
            }
        }
        Ok(())
    }
}

/// Everything one impaired link does. `Default` is a perfect link (limit 1000).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct NetemConfig {
    /// Added delay and jitter.
    pub delay: Option<Delay>,
    /// Loss generator.
    pub loss: Option<Loss>,
    /// `duplicate PCT [CORR]`.
    pub duplicate: Option<Chance>,
    /// `corrupt PCT [CORR]`: flip one random bit of the payload.
    pub corrupt: Option<Chance>,
    /// `reorder PCT [CORR] [gap N]`.
    pub reorder: Option<Reorder>,
    /// `rate RATE ...`: serialisation delay; also keeps packets in order.
    pub rate: Option<Rate>,
    /// `limit PACKETS`: queue length beyond which arriving packets are dropped.
    pub limit_packets: u32,
    /// `order-preserving` (not in Linux netem): a packet never leaves before one
    /// that arrived earlier; jitter then bunches packets instead of reordering them.
    pub order_preserving: bool,
    /// `tick TIME` (not in Linux netem): the period of one tick for times written
    /// as `Nticks`, ns.
    pub tick_ns: u64,
}

impl Default for NetemConfig {
    fn default() -> Self {
        NetemConfig {
            delay: None,
            loss: None,
            duplicate: None,
            corrupt: None,
            reorder: None,
            rate: None,
            limit_packets: DEFAULT_LIMIT_PACKETS,
            order_preserving: false,
            tick_ns: DEFAULT_TICK_NS,
        }
    }
}

/// A configuration netem (or iproute2) would refuse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    /// A jitter table needs a non-zero delay and jitter (iproute2's rule).
    #[error("distribution {0} needs a non-zero delay and jitter")]
    DistributionWithoutJitter(Distribution),
    /// Reordering sends some packets undelayed, so it needs a delay (iproute2's rule).
    #[error("reorder needs a non-zero delay (reordering is sending some packets undelayed)")]
    ReorderWithoutDelay,
    /// `gap` is only meaningful with a reorder probability (iproute2's rule).
    #[error("gap {0} needs a reorder probability > 0")]
    GapWithoutReorder(u32),
    /// The kernel caps jitter to `INT_MAX` ns.
    #[error("jitter {jitter_ns} ns is above netem's limit of {MAX_JITTER_NS} ns")]
    JitterTooLarge {
        /// The jitter asked for, ns.
        jitter_ns: u64,
    },
    /// A zero tick period would make every `ticks` time zero.
    #[error("tick period must be > 0")]
    ZeroTickPeriod,
    /// A zero rate cannot send anything.
    #[error("rate must be at least 8bit (1 byte/s)")]
    ZeroRate,
}

impl NetemConfig {
    /// Checks the cross-field rules netem and iproute2 enforce.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.tick_ns == 0 {
            return Err(ConfigError::ZeroTickPeriod);
        }
        let (latency_ns, jitter_ns) = self
            .delay
            .map(|d| (d.latency.to_ns(self.tick_ns), d.jitter.to_ns(self.tick_ns)))
            .unwrap_or((0, 0));
        if let Some(d) = &self.delay {
            if d.distribution != Distribution::Uniform && (latency_ns == 0 || jitter_ns == 0) {
                return Err(ConfigError::DistributionWithoutJitter(d.distribution));
            }
        }
        if jitter_ns > MAX_JITTER_NS {
            return Err(ConfigError::JitterTooLarge { jitter_ns });
        }
        if let Some(r) = &self.reorder {
            if r.chance.probability.is_zero() {
                if r.gap > 1 {
                    return Err(ConfigError::GapWithoutReorder(r.gap));
                }
            } else if latency_ns == 0 {
                return Err(ConfigError::ReorderWithoutDelay);
            }
        }
        if let Some(r) = &self.rate {
            if r.bytes_per_s == 0 {
                return Err(ConfigError::ZeroRate);
            }
        }
        Ok(())
    }

    /// True when this link does nothing to packets (no delay, loss, ...).
    pub fn is_transparent(&self) -> bool {
        let delay = self
            .delay
            .is_some_and(|d| !d.latency.is_zero() || !d.jitter.is_zero());
        let chance = |c: &Option<Chance>| c.is_some_and(|c| !c.probability.is_zero());
        !delay
            && self.loss.is_none()
            && !chance(&self.duplicate)
            && !chance(&self.corrupt)
            && self.reorder.is_none_or(|r| r.chance.probability.is_zero())
            && self.rate.is_none()
    }
}

impl fmt::Display for NetemConfig {
    /// Canonical netem syntax: options in a fixed order, defaults left out,
    /// times in their largest exact unit, percentages in their shortest exact form.
    /// An empty string is a perfect link.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut sep = "";
        let mut word = |f: &mut fmt::Formatter<'_>| -> fmt::Result {
            f.write_str(sep)?;
            sep = " ";
            Ok(())
        };
        if let Some(d) = &self.delay {
            word(f)?;
            write!(f, "delay {}", d.latency)?;
            if d.jitter != TimeSpec::default() || !d.correlation.is_zero() {
                write!(f, " {}", d.jitter)?;
                if !d.correlation.is_zero() {
                    write!(f, " {}", d.correlation)?;
                }
            }
            if d.distribution != Distribution::Uniform {
                write!(f, " distribution {}", d.distribution)?;
            }
        }
        if let Some(l) = &self.loss {
            word(f)?;
            match l {
                Loss::Random(c) => {
                    f.write_str("loss ")?;
                    c.write(f)?;
                }
                Loss::State {
                    p13,
                    p31,
                    p32,
                    p23,
                    p14,
                } => write!(f, "loss state {p13} {p31} {p32} {p23} {p14}")?,
                Loss::GeModel {
                    p,
                    r,
                    one_minus_h,
                    one_minus_k,
                } => write!(f, "loss gemodel {p} {r} {one_minus_h} {one_minus_k}")?,
            }
        }
        if let Some(c) = &self.duplicate {
            word(f)?;
            f.write_str("duplicate ")?;
            c.write(f)?;
        }
        if let Some(c) = &self.corrupt {
            word(f)?;
            f.write_str("corrupt ")?;
            c.write(f)?;
        }
        if let Some(r) = &self.reorder {
            word(f)?;
            f.write_str("reorder ")?;
            r.chance.write(f)?;
            if r.gap > 1 {
                write!(f, " gap {}", r.gap)?;
            }
        }
        if let Some(r) = &self.rate {
            word(f)?;
            write!(f, "rate {r}")?;
        }
        if self.limit_packets != DEFAULT_LIMIT_PACKETS {
            word(f)?;
            write!(f, "limit {}", self.limit_packets)?;
        }
        if self.order_preserving {
            word(f)?;
            f.write_str("order-preserving")?;
        }
        if self.tick_ns != DEFAULT_TICK_NS {
            word(f)?;
            write!(f, "tick {}", format_ns(self.tick_ns))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_scaling_matches_iproute2() {
        // rint(0.01 * 0xffffffff) = rint(42949672.95)
        assert_eq!(Percent::from_percent(1.0), Some(Percent(42_949_673)));
        assert_eq!(Percent::from_percent(100.0), Some(Percent::ALWAYS));
        assert_eq!(Percent::from_percent(0.0), Some(Percent::ZERO));
        assert_eq!(Percent::from_percent(100.5), None);
        assert_eq!(Percent::from_percent(-1.0), None);
        assert_eq!(Percent::from_percent(f64::NAN), None);
    }

    #[test]
    fn percent_display_is_short_and_exact() {
        assert_eq!(Percent::from_percent(1.0).unwrap().to_string(), "1%");
        assert_eq!(Percent::from_percent(25.0).unwrap().to_string(), "25%");
        assert_eq!(Percent::from_percent(0.5).unwrap().to_string(), "0.5%");
        assert_eq!(Percent::ALWAYS.to_string(), "100%");
        for raw in [1u32, 7, 12345, 0x8000_0000, u32::MAX - 1] {
            let s = Percent(raw).to_string();
            let back = Percent::from_percent(s.trim_end_matches('%').parse().unwrap());
            assert_eq!(back, Some(Percent(raw)), "{s}");
        }
    }

    #[test]
    fn time_display() {
        assert_eq!(format_ns(0), "0ms");
        assert_eq!(format_ns(2_000_000), "2ms");
        assert_eq!(format_ns(2_500_000), "2.5ms");
        assert_eq!(format_ns(500_000), "500us");
        assert_eq!(format_ns(1_000_000_001), "1.000000001s");
        assert_eq!(format_ns(999), "999ns");
        assert_eq!(TimeSpec::Ticks(3).to_string(), "3ticks");
    }

    #[test]
    fn rate_packet_time_matches_kernel_formula() {
        // 1 mbit/s = 125000 B/s: 125 B take 1 ms.
        let r = Rate::from_bits_per_s(1_000_000);
        assert_eq!(r.packet_time_ns(125), 1_000_000);
        let r = Rate {
            packet_overhead_bytes: 3,
            cell_size_bytes: 48,
            cell_overhead_bytes: 5,
            ..r
        };
        // 100 + 3 = 103 B -> 3 cells of 53 B = 159 B.
        assert_eq!(r.packet_time_ns(100), 159 * 1_000_000_000 / 125_000);
        assert_eq!(r.to_string(), "1mbit 3 48 5");
    }
}
