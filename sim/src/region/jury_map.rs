//! Jury verdicts over a (Ke, be) grid.
//!
//! Each point costs one affine evaluation and one verdict by the rule of
//! [`crate::stability::decide`]: the allocation-free checked Jury table, else (high
//! degree, or a tight comparison) the certified winding count. With `radius = r < 1` the map is of
//! `P(r·z)`, whose roots are those of `P` divided by r, so "stable" then means
//! every pole has modulus below r: the ρ ≤ 1 − ε margin region is a Jury map too.

use super::affine::{AffineCharPoly, AffineError};
use crate::netloop::LoopConfig;
use crate::plant::Axis;
use crate::stability::Verdict;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A rectangular grid of couplings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Ke values, N/m, increasing.
    pub ke: Vec<f64>,
    /// be values, N·s/m, increasing.
    pub be: Vec<f64>,
}

impl Grid {
    /// `ke_max/ke_step + 1` × `be_max/be_step + 1` points from 0 (values computed as
    /// `i·step`, not by accumulation).
    pub fn uniform(ke_max: f64, ke_step: f64, be_max: f64, be_step: f64) -> Grid {
        let n = |max: f64, step: f64| (max / step).round() as usize;
        Grid {
            ke: (0..=n(ke_max, ke_step))
                .map(|i| i as f64 * ke_step)
                .collect(),
            be: (0..=n(be_max, be_step))
                .map(|j| j as f64 * be_step)
                .collect(),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.ke.len() * self.be.len()
    }

    /// True when the grid has no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The thesis's grid for Figures 4-4..4-8: Ke 0..1400 step 1 × be 0..25 step 0.1
/// (1401 × 251 points).
pub fn thesis_grid() -> Grid {
    Grid::uniform(1400.0, 1.0, 25.0, 0.1)
}

/// Verdicts on a grid: `verdicts[j * ke.len() + i]` is the verdict at
/// `(ke[i], be[j])`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JuryMap {
    /// The grid.
    pub grid: Grid,
    /// Pole-radius bound tested (1 = ordinary stability).
    pub radius: f64,
    /// Verdict per point, rows of constant be.
    pub verdicts: Vec<Verdict>,
}

impl JuryMap {
    /// Verdict at grid indices `(i, j)`.
    pub fn at(&self, i: usize, j: usize) -> Verdict {
        self.verdicts[j * self.grid.ke.len() + i]
    }

    /// Number of stable points.
    pub fn stable_count(&self) -> usize {
        self.verdicts
            .iter()
            .filter(|v| **v == Verdict::Stable)
            .count()
    }

    /// For each Ke, the stable be values as `(ke, be_min, be_max)` of the stable
    /// points (None when that column has none): the boundary curves of the map.
    pub fn be_bounds(&self) -> Vec<(f64, Option<(f64, f64)>)> {
        let nk = self.grid.ke.len();
        (0..nk)
            .map(|i| {
                let mut lo = None;
                let mut hi = None;
                for (j, &be) in self.grid.be.iter().enumerate() {
                    if self.verdicts[j * nk + i] == Verdict::Stable {
                        lo.get_or_insert(be);
                        hi = Some(be);
                    }
                }
                (self.grid.ke[i], lo.zip(hi))
            })
            .collect()
    }
}

fn row(form: &AffineCharPoly, scale: &[f64], ke: &[f64], be: f64, out: &mut [Verdict]) {
    let mut buf = vec![0.0; form.len()];
    let unit = scale.iter().all(|&s| s == 1.0);
    for (o, &k) in out.iter_mut().zip(ke) {
        form.eval_into(k, be, &mut buf);
        // Scaling by 1 (radius 1) is the identity; skipping it changes no bit.
        if !unit {
            for (c, s) in buf.iter_mut().zip(scale) {
                *c *= s;
            }
        }
        *o = crate::stability::verdict(&buf);
    }
}

fn scale_powers(len: usize, radius: f64) -> Vec<f64> {
    (0..len).map(|i| radius.powi(i as i32)).collect()
}

/// The map on one thread (the benchmark's single-threaded figure).
pub fn jury_map_serial(
    template: &LoopConfig,
    axis: Axis,
    grid: &Grid,
    radius: f64,
) -> Result<JuryMap, AffineError> {
    let form = AffineCharPoly::new(template, axis)?;
    let scale = scale_powers(form.len(), radius);
    let nk = grid.ke.len();
    let mut verdicts = vec![Verdict::Unstable; grid.len()];
    for (j, out) in verdicts.chunks_mut(nk.max(1)).enumerate() {
        row(&form, &scale, &grid.ke, grid.be[j], out);
    }
    Ok(JuryMap {
        grid: grid.clone(),
        radius,
        verdicts,
    })
}

/// The map in parallel over be rows (rayon); `on_row` is called once per finished
/// row (e.g. to advance a progress bar) from whichever thread finished it.
pub fn jury_map(
    template: &LoopConfig,
    axis: Axis,
    grid: &Grid,
    radius: f64,
    on_row: &(dyn Fn() + Sync),
) -> Result<JuryMap, AffineError> {
    let form = AffineCharPoly::new(template, axis)?;
    let scale = scale_powers(form.len(), radius);
    let nk = grid.ke.len();
    let mut verdicts = vec![Verdict::Unstable; grid.len()];
    verdicts
        .par_chunks_mut(nk.max(1))
        .enumerate()
        .for_each(|(j, out)| {
            row(&form, &scale, &grid.ke, grid.be[j], out);
            on_row();
        });
    Ok(JuryMap {
        grid: grid.clone(),
        radius,
        verdicts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::netloop::{Coupling, LoopConfig};
    use crate::plant::PlantSpec;
    use crate::predict::predict;

    fn thesis(k: f64, b: f64, d: usize) -> LoopConfig {
        LoopConfig::symmetric(
            PlantSpec::parse("thesis-x").unwrap(),
            0.01,
            d,
            1.0,
            17.0,
            k,
            b,
            1.0,
        )
    }

    /// The map's verdict equals `predict`'s at sampled points of a coarse grid.
    #[test]
    fn agrees_with_predict_pointwise() {
        for (k, b, d) in [(1.0, 0.0, 1), (30.0, 0.0, 2), (10.0, 0.5, 1)] {
            let t = thesis(k, b, d);
            let g = Grid::uniform(1400.0, 70.0, 25.0, 2.5);
            let m = jury_map_serial(&t, Axis::X, &g, 1.0).unwrap();
            for (j, &be) in g.be.iter().enumerate() {
                for (i, &ke) in g.ke.iter().enumerate() {
                    let mut c = t.clone();
                    c.couplings = [Coupling { ke, be }; 2];
                    let p = predict(&c, Axis::X).unwrap();
                    assert_eq!(m.at(i, j), p.verdict, "k={k} d={d} Ke={ke} be={be}");
                }
            }
            let par = jury_map(&t, Axis::X, &g, 1.0, &|| {}).unwrap();
            assert_eq!(par, m);
        }
    }

    /// The radius map marks exactly the points whose ρ is below the radius.
    #[test]
    fn radius_map_bounds_rho() {
        let t = thesis(10.0, 0.0, 1);
        let g = Grid::uniform(1400.0, 100.0, 25.0, 5.0);
        let r = 0.999;
        let m = jury_map_serial(&t, Axis::X, &g, r).unwrap();
        for (j, &be) in g.be.iter().enumerate() {
            for (i, &ke) in g.ke.iter().enumerate() {
                let mut c = t.clone();
                c.couplings = [Coupling { ke, be }; 2];
                let rho = predict(&c, Axis::X).unwrap().max_root_modulus;
                if (rho - r).abs() > 1e-6 {
                    assert_eq!(
                        m.at(i, j) == Verdict::Stable,
                        rho < r,
                        "Ke={ke} be={be} rho={rho}"
                    );
                }
            }
        }
    }

    #[test]
    fn thesis_grid_size() {
        let g = thesis_grid();
        assert_eq!((g.ke.len(), g.be.len()), (1401, 251));
        assert_eq!(g.be[250], 25.0);
        assert_eq!(g.ke[1400], 1400.0);
    }
}
