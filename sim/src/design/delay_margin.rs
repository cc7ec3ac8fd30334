//! The delay margin of a coupling: the largest cross-path delay d (ticks) such that
//! the loop is stable at every delay from `from` to d.
//!
//! **Search.** Stability need not be monotone in d (a loop can regain stability at a
//! larger delay), so no bisection: every integer delay from `from` upward is judged
//! by the certified rule ([`crate::stability::decide`]) until the first one that is
//! not stable, or until `to` (at most [`MAX_DELAY_TICKS`]). The margin is therefore
//! exact for "stable at every delay up to N" within `[from, to]`; with `scan_all` the
//! search goes on to `to` and lists the delays beyond the first unstable one that are
//! stable again, so nothing in the searched range is hidden.
//!
//! For a loop with uplink/downlink delays the search varies the cross-path base
//! delay only (the template's force-path delays stay fixed); the report says so.

use crate::netloop::charpoly::{char_poly, CharPolyError};
use crate::netloop::config::MAX_DELAY_TICKS;
use crate::netloop::LoopConfig;
use crate::plant::Axis;
use crate::stability::{verdict, Verdict};
use serde::{Deserialize, Serialize};

/// The result of a delay-margin search.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DelayMargin {
    /// First delay searched, ticks.
    pub from: usize,
    /// Last delay the search could reach, ticks.
    pub to: usize,
    /// Largest N with the loop stable at every delay in `from..=N`; None when it is
    /// not stable at `from`.
    pub largest_stable: Option<usize>,
    /// The first delay that is not stable, ticks, and its verdict (unstable or
    /// marginal); None when every delay up to `to` is stable.
    pub first_unstable: Option<(usize, Verdict)>,
    /// With `scan_all`: delays after `first_unstable` (up to `to`) that are stable
    /// again. Empty without `scan_all`.
    pub stable_again: Vec<usize>,
    /// Whether the search went on to `to` after the first non-stable delay.
    pub scanned_all: bool,
}

/// Why a margin search failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MarginError {
    /// The polynomial could not be formed.
    #[error(transparent)]
    CharPoly(#[from] CharPolyError),
    /// `from` is 0, or the range is empty or beyond [`MAX_DELAY_TICKS`].
    #[error("delay range {from}..={to} must satisfy 1 <= from <= to <= {max}", max = MAX_DELAY_TICKS)]
    Range {
        /// First delay.
        from: usize,
        /// Last delay.
        to: usize,
    },
}

/// `template` with both cross-path delays set to `d`.
pub fn with_cross_delay(template: &LoopConfig, d: usize) -> LoopConfig {
    let mut c = template.clone();
    c.delays = [d, d];
    c
}

/// The verdict at cross-path delay `d`.
pub fn verdict_at(template: &LoopConfig, axis: Axis, d: usize) -> Result<Verdict, CharPolyError> {
    let p = char_poly(&with_cross_delay(template, d), axis)?;
    Ok(verdict(p.coeffs()))
}

/// Searches the delay margin of `template` (its couplings, plants, VE, T) on `axis`
/// over `from..=to` (see module docs).
pub fn delay_margin(
    template: &LoopConfig,
    axis: Axis,
    from: usize,
    to: usize,
    scan_all: bool,
) -> Result<DelayMargin, MarginError> {
    if from == 0 || from > to || to > MAX_DELAY_TICKS {
        return Err(MarginError::Range { from, to });
    }
    let mut m = DelayMargin {
        from,
        to,
        largest_stable: None,
        first_unstable: None,
        stable_again: Vec::new(),
        scanned_all: scan_all,
    };
    // Delays are judged in chunks in parallel and taken in order; a chunk may judge
    // a few delays past the first non-stable one, which are then ignored.
    use rayon::prelude::*;
    const CHUNK: usize = 16;
    let mut start = from;
    while start <= to {
        let end = (start + CHUNK - 1).min(to);
        let vs: Vec<Result<Verdict, CharPolyError>> = (start..=end)
            .into_par_iter()
            .map(|d| verdict_at(template, axis, d))
            .collect();
        for (d, v) in (start..=end).zip(vs) {
            match (m.first_unstable, v?) {
                (None, Verdict::Stable) => m.largest_stable = Some(d),
                (None, other) => {
                    m.first_unstable = Some((d, other));
                    if !scan_all {
                        return Ok(m);
                    }
                }
                (Some(_), Verdict::Stable) => m.stable_again.push(d),
                (Some(_), _) => {}
            }
        }
        start = end + 1;
    }
    Ok(m)
}

/// A delay-margin map over `ke × be` (N/m × N·s/m): for each point (rows of
/// constant be, `out[j * ke.len() + i]`) the largest N with the loop stable at every
/// delay in `1..=N`, searched up to `to` ticks (so `Some(to)` means "at least `to`");
/// None when not stable at d = 1. In parallel over rows.
pub fn margin_map(
    template: &LoopConfig,
    axis: Axis,
    ke: &[f64],
    be: &[f64],
    to: usize,
) -> Result<Vec<Option<usize>>, MarginError> {
    use rayon::prelude::*;
    let rows: Result<Vec<Vec<Option<usize>>>, MarginError> = be
        .par_iter()
        .map(|&b| {
            ke.iter()
                .map(|&k| {
                    let mut c = template.clone();
                    c.couplings = [crate::netloop::Coupling { ke: k, be: b }; 2];
                    Ok(delay_margin(&c, axis, 1, to, false)?.largest_stable)
                })
                .collect()
        })
        .collect();
    Ok(rows?.into_iter().flatten().collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::PlantSpec;

    fn cfg(t: f64, ke: f64, be: f64, k: f64) -> LoopConfig {
        LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), t, 1, ke, be, k, 0.0, 1.0)
    }

    /// run's design (k = 10, Ke = 1050, be = 30, T = 1 ms): the roots put the margin
    /// between 25 (ρ = 0.99936) and 30 (ρ = 1.00177).
    #[test]
    fn runs_design_margin() {
        let m = delay_margin(&cfg(0.001, 1050.0, 30.0, 10.0), Axis::X, 1, 100, false).unwrap();
        let n = m.largest_stable.unwrap();
        assert!((25..30).contains(&n), "{m:?}");
        assert_eq!(m.first_unstable.unwrap().0, n + 1);
        assert!(m.stable_again.is_empty());
    }

    /// The thesis's k = 30 pick (Ke = 1, be = 14.8, T = 0.01) has margin 1; a loop
    /// unstable at d = 1 has none.
    #[test]
    fn small_and_no_margin() {
        let m = delay_margin(&cfg(0.01, 1.0, 14.8, 30.0), Axis::X, 1, 50, false).unwrap();
        assert_eq!(m.largest_stable, Some(1));
        assert_eq!(m.first_unstable, Some((2, Verdict::Unstable)));
        let u = delay_margin(&cfg(0.01, 323.0, 0.0, 1.0), Axis::X, 1, 50, false).unwrap();
        assert_eq!(u.largest_stable, None);
        assert_eq!(u.first_unstable.unwrap().0, 1);
        assert!(delay_margin(&cfg(0.01, 1.0, 1.0, 1.0), Axis::X, 0, 5, false).is_err());
        assert!(delay_margin(&cfg(0.01, 1.0, 1.0, 1.0), Axis::X, 1, 5000, false).is_err());
    }

    /// With scan_all, every delay in the range is judged: the list of stable-again
    /// delays equals a brute-force scan.
    #[test]
    fn scan_all_matches_brute_force() {
        let t = cfg(0.01, 1.0, 5.0, 30.0);
        let m = delay_margin(&t, Axis::X, 1, 40, true).unwrap();
        let brute: Vec<usize> = (1..=40)
            .filter(|&d| verdict_at(&t, Axis::X, d).unwrap() == Verdict::Stable)
            .collect();
        let mut got: Vec<usize> = (1..=m.largest_stable.unwrap_or(0)).collect();
        got.extend(&m.stable_again);
        assert_eq!(got, brute, "{m:?}");
    }

    /// The map's entries are the point searches.
    #[test]
    fn map_matches_point_searches() {
        let t = cfg(0.001, 1.0, 1.0, 10.0);
        let (ke, be) = ([1.0, 500.0, 1050.0], [5.0, 30.0]);
        let m = margin_map(&t, Axis::X, &ke, &be, 60).unwrap();
        for (j, &b) in be.iter().enumerate() {
            for (i, &k) in ke.iter().enumerate() {
                let p = delay_margin(&cfg(0.001, k, b, 10.0), Axis::X, 1, 60, false).unwrap();
                assert_eq!(m[j * ke.len() + i], p.largest_stable, "Ke={k} be={b}");
            }
        }
        assert!(
            m.iter().collect::<std::collections::HashSet<_>>().len() > 1,
            "{m:?}"
        );
    }
}
