//! A parser for netem's own option syntax (what follows `tc qdisc ... netem`).
//!
//! It follows iproute2's `q_netem.c`: optional arguments (jitter, correlation,
//! `rate` overheads, ...) are taken only when the next word starts with a digit
//! (or `-` for the signed overheads), a percentage may be written with or without
//! `%`, and `1mbit`-style rates use tc's unit table, case-insensitively. It is
//! stricter than tc where tc is ambiguous: keywords cannot be abbreviated, a
//! keyword may not be repeated, and a non-zero time must carry a unit.

use crate::config::{
    Chance, ConfigError, Delay, Distribution, Loss, NetemConfig, Percent, Rate, Reorder, TimeSpec,
};
use std::str::FromStr;

/// Why a netem option string was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParseError {
    /// A word that is not a netem keyword.
    #[error("unknown keyword '{0}' (expected delay, distribution, loss, duplicate, corrupt, reorder, gap, rate, limit, order-preserving or tick)")]
    UnknownKeyword(String),
    /// A real netem option this model does not implement.
    #[error("'{0}' is a netem option this model does not implement")]
    Unsupported(String),
    /// A keyword at the end of the input without its value.
    #[error("'{keyword}' needs {expected}")]
    MissingValue {
        /// The keyword.
        keyword: &'static str,
        /// What should have followed.
        expected: &'static str,
    },
    /// A value that does not parse.
    #[error("'{keyword}': bad {what} '{value}': {reason}")]
    BadValue {
        /// The keyword the value belongs to.
        keyword: &'static str,
        /// Which value (time, percentage, rate, ...).
        what: &'static str,
        /// The word as written.
        value: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A keyword given twice.
    #[error("'{0}' given twice")]
    Repeated(&'static str),
    /// Well-formed, but a combination netem refuses.
    #[error(transparent)]
    Invalid(#[from] ConfigError),
}

impl FromStr for NetemConfig {
    type Err = ParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        NetemConfig::parse(s)
    }
}

impl NetemConfig {
    /// Parses netem syntax, e.g. `"delay 2ms 500us 25% distribution normal loss 1%"`.
    /// The empty string is a perfect link. Never panics.
    pub fn parse(s: &str) -> Result<NetemConfig, ParseError> {
        Parser {
            words: s.split_ascii_whitespace().collect(),
            pos: 0,
        }
        .run()
    }
}

struct Parser<'a> {
    words: Vec<&'a str>,
    pos: usize,
}

/// Which keywords have been seen (for [`ParseError::Repeated`]).
#[derive(Default)]
struct Seen {
    delay: bool,
    distribution: bool,
    loss: bool,
    duplicate: bool,
    corrupt: bool,
    reorder: bool,
    gap: bool,
    rate: bool,
    limit: bool,
    order: bool,
    tick: bool,
}

fn once(flag: &mut bool, name: &'static str) -> Result<(), ParseError> {
    if std::mem::replace(flag, true) {
        Err(ParseError::Repeated(name))
    } else {
        Ok(())
    }
}

impl<'a> Parser<'a> {
    fn next(
        &mut self,
        keyword: &'static str,
        expected: &'static str,
    ) -> Result<&'a str, ParseError> {
        let w = self
            .words
            .get(self.pos)
            .copied()
            .ok_or(ParseError::MissingValue { keyword, expected })?;
        self.pos += 1;
        Ok(w)
    }

    /// iproute2's `NEXT_IS_NUMBER()`: the next word starts with a digit.
    fn next_is_number(&self) -> bool {
        self.words
            .get(self.pos)
            .is_some_and(|w| w.as_bytes()[0].is_ascii_digit())
    }

    /// iproute2's `NEXT_IS_SIGNED_NUMBER()`.
    fn next_is_signed_number(&self) -> bool {
        self.words
            .get(self.pos)
            .is_some_and(|w| w.as_bytes()[0].is_ascii_digit() || w.starts_with('-'))
    }

    fn percent(
        &mut self,
        keyword: &'static str,
        expected: &'static str,
    ) -> Result<Percent, ParseError> {
        let w = self.next(keyword, expected)?;
        parse_percent(w).map_err(|reason| ParseError::BadValue {
            keyword,
            what: "percentage",
            value: w.into(),
            reason,
        })
    }

    fn opt_percent(&mut self, keyword: &'static str) -> Result<Option<Percent>, ParseError> {
        if self.next_is_number() {
            self.percent(keyword, "a percentage").map(Some)
        } else {
            Ok(None)
        }
    }

    fn chance(&mut self, keyword: &'static str) -> Result<Chance, ParseError> {
        let probability = self.percent(keyword, "a percentage")?;
        let correlation = self.opt_percent(keyword)?.unwrap_or_default();
        Ok(Chance {
            probability,
            correlation,
        })
    }

    fn time(&mut self, keyword: &'static str) -> Result<TimeSpec, ParseError> {
        let w = self.next(keyword, "a time (e.g. 10ms)")?;
        parse_time(w).map_err(|reason| ParseError::BadValue {
            keyword,
            what: "time",
            value: w.into(),
            reason,
        })
    }

    fn int<T: FromStr>(
        &mut self,
        keyword: &'static str,
        what: &'static str,
    ) -> Result<T, ParseError> {
        let w = self.next(keyword, what)?;
        w.parse().map_err(|_| ParseError::BadValue {
            keyword,
            what,
            value: w.into(),
            reason: "not an integer in range",
        })
    }

    fn run(mut self) -> Result<NetemConfig, ParseError> {
        let mut c = NetemConfig::default();
        let mut seen = Seen::default();
        let mut distribution = Distribution::Uniform;
        let mut gap: Option<u32> = None;
        while self.pos < self.words.len() {
            let w = self.words[self.pos];
            self.pos += 1;
            match w {
                "delay" | "latency" => {
                    once(&mut seen.delay, "delay")?;
                    let latency = self.time("delay")?;
                    let mut d = Delay {
                        latency,
                        ..Delay::default()
                    };
                    if self.next_is_number() {
                        d.jitter = self.time("delay")?;
                        d.correlation = self.opt_percent("delay")?.unwrap_or_default();
                    }
                    c.delay = Some(d);
                }
                "distribution" => {
                    once(&mut seen.distribution, "distribution")?;
                    let n = self.next("distribution", "uniform, normal, pareto or paretonormal")?;
                    distribution = Distribution::from_name(n).ok_or(ParseError::BadValue {
                        keyword: "distribution",
                        what: "name",
                        value: n.into(),
                        reason: "expected uniform, normal, pareto or paretonormal",
                    })?;
                }
                "loss" | "drop" => {
                    once(&mut seen.loss, "loss")?;
                    c.loss = Some(self.loss()?);
                }
                "duplicate" => {
                    once(&mut seen.duplicate, "duplicate")?;
                    c.duplicate = Some(self.chance("duplicate")?);
                }
                "corrupt" => {
                    once(&mut seen.corrupt, "corrupt")?;
                    c.corrupt = Some(self.chance("corrupt")?);
                }
                "reorder" => {
                    once(&mut seen.reorder, "reorder")?;
                    c.reorder = Some(Reorder {
                        chance: self.chance("reorder")?,
                        gap: 1,
                    });
                }
                "gap" => {
                    once(&mut seen.gap, "gap")?;
                    gap = Some(self.int("gap", "a packet count")?);
                }
                "rate" => {
                    once(&mut seen.rate, "rate")?;
                    c.rate = Some(self.rate()?);
                }
                "limit" => {
                    once(&mut seen.limit, "limit")?;
                    c.limit_packets = self.int("limit", "a packet count")?;
                }
                "order-preserving" => {
                    once(&mut seen.order, "order-preserving")?;
                    c.order_preserving = true;
                }
                "tick" => {
                    once(&mut seen.tick, "tick")?;
                    match self.time("tick")? {
                        TimeSpec::Nanos(ns) if ns > 0 => c.tick_ns = ns,
                        TimeSpec::Nanos(_) => return Err(ConfigError::ZeroTickPeriod.into()),
                        TimeSpec::Ticks(_) => {
                            return Err(ParseError::BadValue {
                                keyword: "tick",
                                what: "time",
                                value: self.words[self.pos - 1].into(),
                                reason: "the tick period cannot be given in ticks",
                            })
                        }
                    }
                }
                "ecn" | "slot" => return Err(ParseError::Unsupported(w.into())),
                _ => return Err(ParseError::UnknownKeyword(w.into())),
            }
        }
        if distribution != Distribution::Uniform {
            match &mut c.delay {
                Some(d) => d.distribution = distribution,
                None => return Err(ConfigError::DistributionWithoutJitter(distribution).into()),
            }
        }
        // iproute2: a reorder probability implies gap 1; a gap without one is refused.
        match (&mut c.reorder, gap) {
            (Some(r), Some(g)) => r.gap = g.max(1),
            (None, Some(g)) => return Err(ConfigError::GapWithoutReorder(g).into()),
            _ => {}
        }
        c.validate()?;
        Ok(c)
    }

    fn loss(&mut self) -> Result<Loss, ParseError> {
        let w = self
            .words
            .get(self.pos)
            .copied()
            .ok_or(ParseError::MissingValue {
                keyword: "loss",
                expected: "a percentage, random, state or gemodel",
            })?;
        match w {
            "random" => {
                self.pos += 1;
                Ok(Loss::Random(self.chance("loss")?))
            }
            "state" => {
                self.pos += 1;
                let p13 = self.percent("loss", "p13 (a percentage)")?;
                let mut p = [
                    p13,
                    // iproute2's defaults: p31 = 1 - p13, p32 = 0, p23 = 1, p14 = 0.
                    Percent::from_fraction(1.0 - p13.fraction()).unwrap_or_default(),
                    Percent::ZERO,
                    Percent::ALWAYS,
                    Percent::ZERO,
                ];
                for slot in p.iter_mut().skip(1) {
                    match self.opt_percent("loss")? {
                        Some(v) => *slot = v,
                        None => break,
                    }
                }
                Ok(Loss::State {
                    p13: p[0],
                    p31: p[1],
                    p32: p[2],
                    p23: p[3],
                    p14: p[4],
                })
            }
            "gemodel" => {
                self.pos += 1;
                let pp = self.percent("loss", "p (a percentage)")?;
                // iproute2's defaults: r = 100%, 1-h = 100%, 1-k = 0%.
                let mut p = [pp, Percent::ALWAYS, Percent::ALWAYS, Percent::ZERO];
                for slot in p.iter_mut().skip(1) {
                    match self.opt_percent("loss")? {
                        Some(v) => *slot = v,
                        None => break,
                    }
                }
                Ok(Loss::GeModel {
                    p: p[0],
                    r: p[1],
                    one_minus_h: p[2],
                    one_minus_k: p[3],
                })
            }
            _ if w.as_bytes()[0].is_ascii_digit() || w.starts_with('.') => {
                Ok(Loss::Random(self.chance("loss")?))
            }
            _ => {
                self.pos += 1;
                Err(ParseError::BadValue {
                    keyword: "loss",
                    what: "model",
                    value: w.into(),
                    reason: "expected a percentage, random, state or gemodel",
                })
            }
        }
    }

    fn rate(&mut self) -> Result<Rate, ParseError> {
        let w = self.next("rate", "a rate (e.g. 10mbit)")?;
        let bytes_per_s = parse_rate(w).map_err(|reason| ParseError::BadValue {
            keyword: "rate",
            what: "rate",
            value: w.into(),
            reason,
        })?;
        if bytes_per_s == 0 {
            return Err(ConfigError::ZeroRate.into());
        }
        let mut r = Rate {
            bytes_per_s,
            packet_overhead_bytes: 0,
            cell_size_bytes: 0,
            cell_overhead_bytes: 0,
        };
        if self.next_is_signed_number() {
            r.packet_overhead_bytes = self.int("rate", "a packet overhead in bytes")?;
            if self.next_is_number() {
                r.cell_size_bytes = self.int("rate", "a cell size in bytes")?;
                if self.next_is_signed_number() {
                    r.cell_overhead_bytes = self.int("rate", "a cell overhead in bytes")?;
                }
            }
        }
        Ok(r)
    }
}

/// A non-negative decimal `digits[.digits]` as (mantissa, fraction digits).
fn parse_decimal(s: &str) -> Option<(u128, u32)> {
    let (int, frac) = match s.split_once('.') {
        Some((i, f)) => (i, f),
        None => (s, ""),
    };
    if int.is_empty() && frac.is_empty() {
        return None;
    }
    if !int.bytes().chain(frac.bytes()).all(|b| b.is_ascii_digit()) || int.len() + frac.len() > 30 {
        return None;
    }
    let mut m: u128 = 0;
    for b in int.bytes().chain(frac.bytes()) {
        m = m * 10 + u128::from(b - b'0');
    }
    Some((m, frac.len() as u32))
}

/// `2ms`, `500us`, `500µs`, `1.5s`, `40ns`, `3ticks`; a bare `0` is zero.
pub(crate) fn parse_time(w: &str) -> Result<TimeSpec, &'static str> {
    let split = w
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(w.len());
    let (num, unit) = w.split_at(split);
    let (m, frac) = parse_decimal(num).ok_or("not a number")?;
    let unit = unit.to_ascii_lowercase();
    let scale: u128 = match unit.as_str() {
        "s" | "sec" | "secs" => 1_000_000_000,
        "ms" | "msec" | "msecs" => 1_000_000,
        "us" | "usec" | "usecs" | "µs" | "μs" => 1_000,
        "ns" | "nsec" | "nsecs" => 1,
        "tick" | "ticks" => {
            let d = 10u128.pow(frac);
            if m % d != 0 {
                return Err("a tick count must be whole");
            }
            return u64::try_from(m / d)
                .map(TimeSpec::Ticks)
                .map_err(|_| "too large");
        }
        "" if m == 0 => 1,
        "" => return Err("needs a unit: s, ms, us, ns or ticks"),
        _ => return Err("unknown unit (expected s, ms, us, ns or ticks)"),
    };
    let d = 10u128.pow(frac);
    let n = m.checked_mul(scale).ok_or("too large")?;
    if n % d != 0 {
        return Err("finer than 1 ns");
    }
    u64::try_from(n / d)
        .map(TimeSpec::Nanos)
        .map_err(|_| "too large")
}

/// `25%` or `25` (both 25 %, as iproute2), in `[0, 100]`.
pub(crate) fn parse_percent(w: &str) -> Result<Percent, &'static str> {
    let num = w.strip_suffix('%').unwrap_or(w);
    if num.is_empty() || !num.bytes().all(|b| b.is_ascii_digit() || b == b'.') {
        return Err("not a percentage");
    }
    let v: f64 = num.parse().map_err(|_| "not a percentage")?;
    Percent::from_percent(v).ok_or("must be between 0% and 100%")
}

/// tc's rate units (case-insensitive): `bit` (also bare numbers), `kbit`, `mbit`,
/// `gbit`, `tbit`, `kibit`.., and bytes `bps`, `kbps`, `mbps`.. (`kbps` is
/// kilo*bytes* per second, as in tc). Returns bytes per second, truncated.
pub(crate) fn parse_rate(w: &str) -> Result<u64, &'static str> {
    let split = w
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(w.len());
    let (num, unit) = w.split_at(split);
    let (m, frac) = parse_decimal(num).ok_or("not a number")?;
    const K: u128 = 1000;
    const KI: u128 = 1024;
    let bits_scale: u128 = match unit.to_ascii_lowercase().as_str() {
        "" | "bit" => 1,
        "kbit" => K,
        "mbit" => K * K,
        "gbit" => K * K * K,
        "tbit" => K * K * K * K,
        "kibit" => KI,
        "mibit" => KI * KI,
        "gibit" => KI * KI * KI,
        "tibit" => KI * KI * KI * KI,
        "bps" => 8,
        "kbps" => 8 * K,
        "mbps" => 8 * K * K,
        "gbps" => 8 * K * K * K,
        "tbps" => 8 * K * K * K * K,
        "kibps" => 8 * KI,
        "mibps" => 8 * KI * KI,
        "gibps" => 8 * KI * KI * KI,
        "tibps" => 8 * KI * KI * KI * KI,
        "%" => return Err("rates relative to the device speed are not supported"),
        _ => return Err("unknown unit (expected bit, kbit, mbit, gbit, bps, kbps, ...)"),
    };
    let bits_num = m.checked_mul(bits_scale).ok_or("too large")?;
    let bytes = bits_num / (10u128.pow(frac) * 8);
    u64::try_from(bytes).map_err(|_| "too large")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn p(pct: f64) -> Percent {
        Percent::from_percent(pct).unwrap()
    }

    #[test]
    fn example_from_the_issue() {
        let c = NetemConfig::parse("delay 2ms 500us 25% distribution normal loss 1%").unwrap();
        assert_eq!(
            c.delay,
            Some(Delay {
                latency: TimeSpec::Nanos(2_000_000),
                jitter: TimeSpec::Nanos(500_000),
                correlation: p(25.0),
                distribution: Distribution::Normal,
            })
        );
        assert_eq!(c.loss, Some(Loss::Random(Chance::new(p(1.0)))));
        assert_eq!(c.limit_packets, 1000);
        assert_eq!(
            c.to_string(),
            "delay 2ms 500us 25% distribution normal loss 1%"
        );
    }

    #[test]
    fn every_option() {
        let c = NetemConfig::parse(
            "limit 50 delay 10ms 1ms loss random 1% 25% duplicate 2 corrupt 0.1% 5% \
             reorder 25% 50% gap 5 rate 1mbit 20 48 -2 tick 500us order-preserving",
        )
        .unwrap();
        assert_eq!(c.limit_packets, 50);
        assert_eq!(
            c.loss,
            Some(Loss::Random(Chance {
                probability: p(1.0),
                correlation: p(25.0)
            }))
        );
        assert_eq!(c.duplicate, Some(Chance::new(p(2.0))));
        assert_eq!(
            c.reorder,
            Some(Reorder {
                chance: Chance {
                    probability: p(25.0),
                    correlation: p(50.0)
                },
                gap: 5
            })
        );
        assert_eq!(
            c.rate,
            Some(Rate {
                bytes_per_s: 125_000,
                packet_overhead_bytes: 20,
                cell_size_bytes: 48,
                cell_overhead_bytes: -2
            })
        );
        assert_eq!(c.tick_ns, 500_000);
        assert!(c.order_preserving);
        assert_eq!(
            c.to_string(),
            "delay 10ms 1ms loss 1% 25% duplicate 2% corrupt 0.1% 5% reorder 25% 50% gap 5 \
             rate 1mbit 20 48 -2 limit 50 order-preserving tick 500us"
        );
    }

    #[test]
    fn loss_models_and_defaults() {
        let c = NetemConfig::parse("loss state 1%").unwrap();
        assert_eq!(
            c.loss,
            Some(Loss::State {
                p13: p(1.0),
                p31: p(99.0),
                p32: Percent::ZERO,
                p23: Percent::ALWAYS,
                p14: Percent::ZERO
            })
        );
        let c = NetemConfig::parse("loss gemodel 1% 10%").unwrap();
        assert_eq!(
            c.loss,
            Some(Loss::GeModel {
                p: p(1.0),
                r: p(10.0),
                one_minus_h: Percent::ALWAYS,
                one_minus_k: Percent::ZERO
            })
        );
        assert_eq!(c.to_string(), "loss gemodel 1% 10% 100% 0%");
        let c = NetemConfig::parse("drop 3%").unwrap();
        assert_eq!(c.loss, Some(Loss::Random(Chance::new(p(3.0)))));
    }

    #[test]
    fn units() {
        let t = |s: &str| parse_time(s);
        assert_eq!(t("1s"), Ok(TimeSpec::Nanos(1_000_000_000)));
        assert_eq!(t("1.5ms"), Ok(TimeSpec::Nanos(1_500_000)));
        assert_eq!(t("250us"), Ok(TimeSpec::Nanos(250_000)));
        assert_eq!(t("250µs"), Ok(TimeSpec::Nanos(250_000)));
        assert_eq!(t("250USEC"), Ok(TimeSpec::Nanos(250_000)));
        assert_eq!(t("7ns"), Ok(TimeSpec::Nanos(7)));
        assert_eq!(t("3ticks"), Ok(TimeSpec::Ticks(3)));
        assert_eq!(t("0"), Ok(TimeSpec::Nanos(0)));
        assert!(t("10").is_err());
        assert!(t("1.5ns").is_err());
        assert!(t("1.5ticks").is_err());
        assert!(t("ms").is_err());
        assert!(t("1..2ms").is_err());
        assert_eq!(parse_rate("1mbit"), Ok(125_000));
        assert_eq!(parse_rate("1Mbit"), Ok(125_000));
        assert_eq!(parse_rate("8000"), Ok(1000));
        assert_eq!(parse_rate("1kbps"), Ok(1000));
        assert_eq!(parse_rate("1kibit"), Ok(128));
        assert!(parse_rate("1furlong").is_err());
    }

    #[test]
    fn ticks_resolve_with_the_tick_period() {
        let c = NetemConfig::parse("delay 3ticks tick 2ms").unwrap();
        assert_eq!(c.delay.unwrap().latency.to_ns(c.tick_ns), 6_000_000);
        assert_eq!(c.to_string(), "delay 3ticks tick 2ms");
    }

    #[test]
    fn clear_errors() {
        use ParseError::*;
        let e = |s: &str| NetemConfig::parse(s).unwrap_err();
        assert_eq!(
            e("delay"),
            MissingValue {
                keyword: "delay",
                expected: "a time (e.g. 10ms)"
            }
        );
        assert!(matches!(e("delay 10"), BadValue { what: "time", .. }));
        assert!(matches!(
            e("loss 101%"),
            BadValue {
                what: "percentage",
                ..
            }
        ));
        assert!(matches!(e("loss banana"), BadValue { what: "model", .. }));
        assert_eq!(e("frobnicate"), UnknownKeyword("frobnicate".into()));
        assert_eq!(e("ecn"), Unsupported("ecn".into()));
        assert_eq!(e("loss 1% loss 2%"), Repeated("loss"));
        assert_eq!(e("reorder 10%"), Invalid(ConfigError::ReorderWithoutDelay));
        assert_eq!(
            e("delay 10ms gap 5"),
            Invalid(ConfigError::GapWithoutReorder(5))
        );
        assert_eq!(
            e("delay 10ms distribution normal"),
            Invalid(ConfigError::DistributionWithoutJitter(Distribution::Normal))
        );
        assert!(matches!(
            e("delay 10ms 3s"),
            Invalid(ConfigError::JitterTooLarge { .. })
        ));
        assert_eq!(e("rate 7bit"), Invalid(ConfigError::ZeroRate));
        assert!(matches!(e("limit -1"), BadValue { .. }));
        assert!(matches!(e("tick 0"), Invalid(ConfigError::ZeroTickPeriod)));
        // Every error has a message.
        assert!(!e("delay").to_string().is_empty());
    }

    #[test]
    fn gap_zero_is_gap_one_and_reorder_defaults_to_gap_one() {
        let c = NetemConfig::parse("delay 10ms reorder 25% gap 0").unwrap();
        assert_eq!(c.reorder.unwrap().gap, 1);
        assert_eq!(c.to_string(), "delay 10ms reorder 25%");
    }

    fn arb_percent() -> impl Strategy<Value = Percent> {
        prop_oneof![
            Just(Percent::ZERO),
            Just(Percent::ALWAYS),
            any::<u32>().prop_map(Percent),
            (0u32..=10000).prop_map(|x| Percent::from_percent(f64::from(x) / 100.0).unwrap()),
        ]
    }

    fn arb_time() -> impl Strategy<Value = TimeSpec> {
        prop_oneof![
            (0u64..=10_000_000_000).prop_map(TimeSpec::Nanos),
            (0u64..=10_000).prop_map(|ms| TimeSpec::Nanos(ms * 1_000_000)),
            (0u64..=100).prop_map(TimeSpec::Ticks),
        ]
    }

    fn arb_chance() -> impl Strategy<Value = Chance> {
        (arb_percent(), arb_percent()).prop_map(|(probability, correlation)| Chance {
            probability,
            correlation,
        })
    }

    prop_compose! {
        fn arb_config()(
            delay in proptest::option::of((arb_time(), arb_time(), arb_percent(), 0u8..4)),
            loss in proptest::option::of(prop_oneof![
                arb_chance().prop_map(Loss::Random),
                proptest::array::uniform5(arb_percent()).prop_map(|p| Loss::State {
                    p13: p[0], p31: p[1], p32: p[2], p23: p[3], p14: p[4] }),
                proptest::array::uniform4(arb_percent()).prop_map(|p| Loss::GeModel {
                    p: p[0], r: p[1], one_minus_h: p[2], one_minus_k: p[3] }),
            ]),
            duplicate in proptest::option::of(arb_chance()),
            corrupt in proptest::option::of(arb_chance()),
            reorder in proptest::option::of((arb_chance(), 1u32..10)),
            rate in proptest::option::of((1u64..10_000_000_000, -100i32..100, 0u32..100, -10i32..10)),
            limit_packets in 0u32..5000,
            order_preserving in any::<bool>(),
            tick_ns in 1u64..10_000_000,
        ) -> NetemConfig {
            NetemConfig {
                delay: delay.map(|(latency, jitter, correlation, d)| Delay {
                    latency,
                    jitter,
                    correlation,
                    distribution: [Distribution::Uniform, Distribution::Normal,
                        Distribution::Pareto, Distribution::ParetoNormal][d as usize],
                }),
                loss,
                duplicate,
                corrupt,
                reorder: reorder.map(|(chance, gap)| Reorder { chance, gap }),
                rate: rate.map(|(bytes_per_s, o, cs, co)| Rate {
                    bytes_per_s,
                    packet_overhead_bytes: o,
                    cell_size_bytes: cs,
                    cell_overhead_bytes: if cs == 0 { 0 } else { co },
                }),
                limit_packets,
                order_preserving,
                tick_ns,
            }
        }
    }

    proptest! {
        /// Display prints canonical syntax that parses back to the same config.
        #[test]
        fn display_parse_round_trip(c in arb_config()) {
            prop_assume!(c.validate().is_ok());
            let text = c.to_string();
            let back = NetemConfig::parse(&text);
            prop_assert_eq!(back.as_ref(), Ok(&c), "text: {}", text);
            // And canonical text is a fixed point.
            prop_assert_eq!(back.unwrap().to_string(), text);
        }

        /// Arbitrary input never panics.
        #[test]
        fn parse_never_panics(s in "\\PC{0,60}") {
            let _ = NetemConfig::parse(&s);
        }

        /// Arbitrary sequences of real keywords and values never panic.
        #[test]
        fn keyword_soup_never_panics(words in proptest::collection::vec(prop_oneof![
            Just("delay"), Just("loss"), Just("state"), Just("gemodel"), Just("random"),
            Just("rate"), Just("gap"), Just("reorder"), Just("limit"), Just("10ms"),
            Just("5%"), Just("-3"), Just("1mbit"), Just("distribution"), Just("normal"),
            Just("duplicate"), Just("corrupt"), Just("0"), Just("tick"), Just("2ticks"),
        ], 0..12)) {
            let _ = NetemConfig::parse(&words.join(" "));
        }
    }
}
