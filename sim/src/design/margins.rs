//! Design with explicit margins: the (Ke, be) region stable at d, the region still
//! stable at d + 1 (a one-tick delay margin), and the region with every pole inside
//! radius 1 − ε (a damping margin), and the recommended point in all three.
//!
//! **Recommendation rule.** Among grid points stable at d + 1 with ρ(d) ≤ 1 − ε, the
//! one with the smallest ρ at d (fastest decay of the slowest mode). Ties go to
//! the smaller be, then the smaller Ke (the lower grid index, rows of constant be). A pick on the grid's edge is reported as such:
//! a larger grid may do better.

use crate::lti::max_modulus;
use crate::netloop::charpoly::char_poly;
use crate::netloop::{Coupling, LoopConfig};
use crate::plant::Axis;
use crate::region::{jury_map, AffineError, Grid, JuryMap};
use crate::stability::Verdict;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Class of a grid point in a design map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PointClass {
    /// Not stable at d (unstable or marginal).
    UnstableAtD,
    /// Stable at d, not at d + 1.
    StableAtDOnly,
    /// Stable at d and d + 1, but ρ(d) > 1 − ε.
    StableWithDelayMargin,
    /// Stable at d + 1 and ρ(d) ≤ 1 − ε: every margin holds.
    AllMargins,
}

/// One evaluated coupling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PointReport {
    /// Coupling spring, N/m.
    pub ke: f64,
    /// Coupling damper, N·s/m.
    pub be: f64,
    /// Verdict at d.
    pub verdict_d: Verdict,
    /// Verdict at d + 1.
    pub verdict_d_plus_1: Verdict,
    /// ρ at d.
    pub rho_d: f64,
    /// ρ at d + 1.
    pub rho_d_plus_1: f64,
    /// Largest delay (ticks, up to [`MAX_DELAY_SEARCH`]) at which the loop is still
    /// stable; None if unstable at d.
    pub max_stable_delay: Option<usize>,
}

/// How far the delay margin search goes, ticks (the largest delay a loop may have).
pub const MAX_DELAY_SEARCH: usize = crate::netloop::config::MAX_DELAY_TICKS;

/// The result of a design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// The grid.
    pub grid: Grid,
    /// Design delay d, ticks.
    pub delay: usize,
    /// Damping margin ε (ρ ≤ 1 − ε).
    pub epsilon: f64,
    /// Class per point, rows of constant be (`classes[j * ke.len() + i]`).
    pub classes: Vec<PointClass>,
    /// Counts per class, in [`PointClass`] order.
    pub counts: [usize; 4],
    /// The recommendation, if any point meets every margin.
    pub recommended: Option<PointReport>,
    /// Whether the recommended point is on the grid's edge.
    pub recommended_on_grid_edge: bool,
}

fn with_delay(template: &LoopConfig, d: usize) -> LoopConfig {
    let mut c = template.clone();
    c.delays = [d, d];
    c
}

/// Evaluates one coupling: verdicts and ρ at d and d + 1, and the largest stable
/// delay.
pub fn evaluate(template: &LoopConfig, axis: Axis, ke: f64, be: f64) -> Option<PointReport> {
    let d = template.delays[0];
    let mut c = template.clone();
    c.couplings = [Coupling { ke, be }; 2];
    let at = |dd: usize| -> Option<(Verdict, f64)> {
        let p = char_poly(&with_delay(&c, dd), axis).ok()?;
        let v = crate::stability::verdict(p.coeffs());
        Some((v, max_modulus(&p.roots())))
    };
    let (v0, r0) = at(d)?;
    let (v1, r1) = at(d + 1)?;
    // d + 1 is already judged (v1); the search for the largest stable delay goes on
    // from d + 2.
    let max_stable_delay = if v0 != Verdict::Stable {
        None
    } else if d + 1 > MAX_DELAY_SEARCH || v1 != Verdict::Stable {
        Some(d)
    } else if d + 2 > MAX_DELAY_SEARCH {
        Some(d + 1)
    } else {
        // Every delay from d + 2 up, in order (`delay_margin`'s exhaustive search).
        let m = super::delay_margin::delay_margin(&c, axis, d + 2, MAX_DELAY_SEARCH, false).ok()?;
        Some(m.largest_stable.unwrap_or(d + 1))
    };
    Some(PointReport {
        ke,
        be,
        verdict_d: v0,
        verdict_d_plus_1: v1,
        rho_d: r0,
        rho_d_plus_1: r1,
        max_stable_delay,
    })
}

/// Maps and recommendation for `template` (plants, T, VE, Ks, delay d) over `grid`
/// with damping margin `epsilon`. `on_row` is called once per finished map row
/// (3 maps) and once per candidate-evaluation chunk, for a progress bar; see
/// [`design_work_units`].
pub fn design(
    template: &LoopConfig,
    axis: Axis,
    grid: &Grid,
    epsilon: f64,
    on_row: &(dyn Fn() + Sync),
) -> Result<Design, AffineError> {
    let d = template.delays[0];
    let m_d: JuryMap = jury_map(template, axis, grid, 1.0, on_row)?;
    let m_d1 = jury_map(&with_delay(template, d + 1), axis, grid, 1.0, on_row)?;
    let m_eps = jury_map(template, axis, grid, 1.0 - epsilon, on_row)?;
    let classes: Vec<PointClass> = (0..grid.len())
        .map(|k| {
            let s = |m: &JuryMap| m.verdicts[k] == Verdict::Stable;
            if !s(&m_d) {
                PointClass::UnstableAtD
            } else if !s(&m_d1) {
                PointClass::StableAtDOnly
            } else if !s(&m_eps) {
                PointClass::StableWithDelayMargin
            } else {
                PointClass::AllMargins
            }
        })
        .collect();
    let mut counts = [0usize; 4];
    for c in &classes {
        counts[*c as usize] += 1;
    }
    let nk = grid.ke.len();
    // ρ of every candidate (roots), in parallel chunks.
    let cand: Vec<usize> = (0..grid.len())
        .filter(|&k| classes[k] == PointClass::AllMargins)
        .collect();
    let chunk = cand.len().div_ceil(grid.be.len().max(1)).max(1);
    let best = cand
        .par_chunks(chunk)
        .map(|ks| {
            let mut best: Option<(f64, usize)> = None;
            for &k in ks {
                let (ke, be) = (grid.ke[k % nk], grid.be[k / nk]);
                let mut c = template.clone();
                c.couplings = [Coupling { ke, be }; 2];
                if let Ok(p) = char_poly(&c, axis) {
                    let r = max_modulus(&p.roots());
                    if best.is_none_or(|(br, bk)| r < br || (r == br && k < bk)) {
                        best = Some((r, k));
                    }
                }
            }
            on_row();
            best
        })
        .reduce(
            || None,
            |a, b| match (a, b) {
                (Some(x), Some(y)) => Some(if y.0 < x.0 || (y.0 == x.0 && y.1 < x.1) {
                    y
                } else {
                    x
                }),
                (x, None) => x,
                (None, y) => y,
            },
        );
    let (recommended, edge) = match best {
        Some((_, k)) => {
            let (i, j) = (k % nk, k / nk);
            let edge = i == 0 || j == 0 || i + 1 == nk || j + 1 == grid.be.len();
            (evaluate(template, axis, grid.ke[i], grid.be[j]), edge)
        }
        None => (None, false),
    };
    Ok(Design {
        grid: grid.clone(),
        delay: d,
        epsilon,
        classes,
        counts,
        recommended,
        recommended_on_grid_edge: edge,
    })
}

/// How many times [`design`] calls `on_row` at most (for a progress bar's length).
pub fn design_work_units(grid: &Grid) -> u64 {
    4 * grid.be.len() as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::PlantSpec;

    fn thesis(k: f64, d: usize) -> LoopConfig {
        LoopConfig::symmetric(
            PlantSpec::parse("thesis-x").unwrap(),
            0.01,
            d,
            1.0,
            17.0,
            k,
            0.0,
            1.0,
        )
    }

    #[test]
    fn recommendation_meets_every_margin() {
        let t = thesis(10.0, 1);
        let g = Grid::uniform(1400.0, 20.0, 25.0, 0.5);
        let d = design(&t, Axis::X, &g, 0.001, &|| {}).unwrap();
        let r = d.recommended.expect("a point meets every margin");
        assert_eq!(r.verdict_d, Verdict::Stable);
        assert_eq!(r.verdict_d_plus_1, Verdict::Stable);
        assert!(r.rho_d <= 1.0 - 0.001, "{r:?}");
        assert!(r.max_stable_delay.unwrap() >= 2);
        assert_eq!(d.counts.iter().sum::<usize>(), g.len());
        // No candidate has a smaller ρ (brute force on a subsample).
        for (j, &be) in g.be.iter().enumerate().step_by(5) {
            for (i, &ke) in g.ke.iter().enumerate().step_by(5) {
                if d.classes[j * g.ke.len() + i] == PointClass::AllMargins {
                    let p = evaluate(&t, Axis::X, ke, be).unwrap();
                    assert!(p.rho_d >= r.rho_d, "{p:?} beats {r:?}");
                }
            }
        }
    }

    /// The thesis's k = 30 pick (Ke = 1, be = 14.8) is stable at d = 1 only.
    #[test]
    fn thesis_k30_pick_has_no_delay_margin() {
        let p = evaluate(&thesis(30.0, 1), Axis::X, 1.0, 14.8).unwrap();
        assert_eq!(p.verdict_d, Verdict::Stable);
        assert_eq!(p.verdict_d_plus_1, Verdict::Unstable);
        assert_eq!(p.max_stable_delay, Some(1));
    }
}
