//! Properties of the Jury region maps that the theory implies.
//!
//! 1. **Nested in d.** For the thesis plants a larger delay never makes a coupling
//!    stable that was unstable: stable(d + 1) ⊆ stable(d) on every grid point.
//! 2. **Exact 1/k scaling of spring regions.** With a spring VE the loop depends
//!    on (Ke, be) only through k·h(z) = (k·be + T·k·Ke) z − k·be, so the region for
//!    spring k is the k = 1 region scaled by 1/k: stable(k; Ke, be) =
//!    stable(1; k·Ke, k·be). Rounding can flip a verdict only within a grid step of
//!    the boundary, which the test allows and counts.

use proptest::prelude::*;
use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};
use sim::region::{jury_map_serial, Grid};
use sim::stability::Verdict;

fn spring(plant: &str, k: f64, d: usize) -> LoopConfig {
    LoopConfig::symmetric(
        PlantSpec::parse(plant).unwrap(),
        0.01,
        d,
        1.0,
        17.0,
        k,
        0.0,
        1.0,
    )
}

fn is_boundary(m: &sim::region::JuryMap, i: usize, j: usize) -> bool {
    let (nk, nb) = (m.grid.ke.len(), m.grid.be.len());
    let v = m.at(i, j);
    let mut near = false;
    for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
        let (a, b) = (i as i64 + di, j as i64 + dj);
        if a >= 0 && b >= 0 && (a as usize) < nk && (b as usize) < nb {
            near |= m.at(a as usize, b as usize) != v;
        }
    }
    near || v == Verdict::Marginal
}

#[test]
fn regions_are_nested_in_the_delay() {
    let g = Grid::uniform(1400.0, 10.0, 25.0, 0.25);
    for (plant, axis) in [
        ("thesis-x", Axis::X),
        ("thesis-y", Axis::Y),
        ("thesis-z", Axis::Z),
    ] {
        for k in [0.05, 1.0, 10.0, 30.0] {
            let mut prev = jury_map_serial(&spring(plant, k, 1), axis, &g, 1.0).unwrap();
            for d in 2..=4 {
                let m = jury_map_serial(&spring(plant, k, d), axis, &g, 1.0).unwrap();
                for (n, (a, b)) in m.verdicts.iter().zip(&prev.verdicts).enumerate() {
                    assert!(
                        !(*a == Verdict::Stable && *b != Verdict::Stable),
                        "{plant} k={k}: stable at d={d} but not at d={} at Ke={} be={}",
                        d - 1,
                        g.ke[n % g.ke.len()],
                        g.be[n / g.ke.len()]
                    );
                }
                assert!(m.stable_count() <= prev.stable_count());
                prev = m;
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Region(k) on grid G equals region(1) on grid k·G, except at boundary cells.
    #[test]
    fn spring_regions_scale_as_one_over_k(k in 0.05f64..40.0, d in 1usize..4) {
        let g = Grid::uniform(1400.0, 25.0, 25.0, 0.5);
        let scaled = Grid {
            ke: g.ke.iter().map(|x| x * k).collect(),
            be: g.be.iter().map(|x| x * k).collect(),
        };
        let a = jury_map_serial(&spring("thesis-x", k, d), Axis::X, &g, 1.0).unwrap();
        let b = jury_map_serial(&spring("thesis-x", 1.0, d), Axis::X, &scaled, 1.0).unwrap();
        let nk = g.ke.len();
        let mut flips = 0;
        for (n, (x, y)) in a.verdicts.iter().zip(&b.verdicts).enumerate() {
            if x != y {
                prop_assert!(is_boundary(&a, n % nk, n / nk),
                    "k={} d={}: verdicts differ away from the boundary at Ke={} be={}",
                    k, d, g.ke[n % nk], g.be[n / nk]);
                flips += 1;
            }
        }
        prop_assert!(flips * 1000 <= a.verdicts.len(), "{} boundary flips", flips);
    }
}
