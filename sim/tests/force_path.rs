//! Uplink and downlink delays (issue #14): the per-tick code, the polynomial and the
//! probed state matrix describe one loop, and the prediction says what the offline
//! simulation of that loop does, on both sides of the margin.

use nalgebra::Complex;
use proptest::prelude::*;
use sim::netloop::charpoly::{char_poly, char_poly_general};
use sim::netloop::offline::simulate;
use sim::netloop::state_matrix::state_eigenvalues;
use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};
use sim::predict::predict;
use sim::stability::Verdict;

fn cfg(t: f64, d: usize, ke: f64, be: f64, k: f64, u: [usize; 2], w: [usize; 2]) -> LoopConfig {
    let mut c = LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), t, d, ke, be, k, 0.0, 1.0);
    c.uplink = u;
    c.downlink = w;
    c
}

/// Deviation of C₁ from its predicted steady state: max over the last tenth of the
/// run divided by the max over the first tenth (decay < 1, growth > 1).
fn envelope_ratio(c: &LoopConfig, ticks: u64) -> f64 {
    let tr = simulate(c, ticks).unwrap();
    let css = 1.0; // R = ±1 N steps: C₁ → 1 N (4-56)
    let c1: Vec<f64> = tr.server.iter().map(|r| (r.c1[0] - css).abs()).collect();
    let n = c1.len();
    let win = |a: usize, b: usize| c1[a..b].iter().cloned().fold(0.0, f64::max);
    win(9 * n / 10, n) / win(0, n / 10)
}

/// The wiring: the server's Y is the client's of u ticks before, the force a user
/// applies is the server's of w ticks before, and the recorded ticks say so.
#[test]
fn delay_lines_sit_where_the_model_says() {
    let c = cfg(0.001, 1, 1050.0, 30.0, 10.0, [3, 4], [2, 5]);
    let tr = simulate(&c, 200).unwrap();
    for n in 20..200usize {
        assert_eq!(tr.server[n].y1, tr.user1[n - 3].y, "tick {n}");
        assert_eq!(tr.server[n].y2, tr.user2[n - 4].y, "tick {n}");
        assert_eq!(tr.user1[n].c, tr.server[n - 2].c1, "tick {n}");
        assert_eq!(tr.user2[n].c[0], -tr.server[n - 5].c1[0], "tick {n}");
        assert_eq!(tr.user1[n].c_tick, Some(n as u64 - 2));
        assert_eq!(tr.server[n].y2_tick, Some(n as u64 - 4));
        // Cross paths: d21 = 1 + u2 + w1 = 7, d12 = 1 + u1 + w2 = 9.
        assert_eq!(tr.user1[n].xj_tick, Some(n as u64 - 7));
        assert_eq!(tr.user2[n].xj_tick, Some(n as u64 - 9));
        assert_eq!(tr.user1[n].o[0], tr.user1[n].x[0] - tr.user2[n - 7].x[0]);
    }
    // Zero force-path delays: the recorded ticks of today's loop.
    let z = simulate(&cfg(0.001, 1, 1050.0, 30.0, 10.0, [0, 0], [0, 0]), 10).unwrap();
    assert!(z.user1.iter().all(|r| r.c_tick == Some(r.tick)));
    assert!(z.server.iter().all(|r| r.y1_tick == Some(r.tick)));
}

/// The 5 ms netem case (run's design, T = 1 ms, u = w = 5: the remote
/// velocity 11 ticks old) is predicted unstable, and the offline loop diverges;
/// the same coupling with the cross path alone at 11 ticks is stable and converges.
#[test]
fn five_ms_each_way_is_predicted_as_it_runs() {
    let netem = cfg(0.001, 1, 1050.0, 30.0, 10.0, [5, 5], [5, 5]);
    assert_eq!(netem.cross_delays(), [11, 11]);
    let p = predict(&netem, Axis::X).unwrap();
    assert_eq!(p.verdict, Verdict::Unstable, "{:?}", p.decision);
    let grow = envelope_ratio(&netem, 3000);
    assert!(grow > 10.0, "diverges: ratio {grow}");
    let cross_only = cfg(0.001, 11, 1050.0, 30.0, 10.0, [0, 0], [0, 0]);
    assert_eq!(
        predict(&cross_only, Axis::X).unwrap().verdict,
        Verdict::Stable
    );
    let decay = envelope_ratio(&cross_only, 20_000);
    assert!(decay < 0.1, "converges: ratio {decay}");
}

/// Both sides of the force-path margin: a soft coupling (Ke = 20, be = 5, k = 10,
/// T = 1 ms) for u = w growing; the prediction and the offline loop agree at
/// every delay, and both verdicts occur.
#[test]
fn prediction_matches_offline_class_across_the_margin() {
    let mut seen = [false; 2];
    for f in [0usize, 2, 5, 10, 20, 40, 80] {
        let c = cfg(0.001, 1, 20.0, 5.0, 10.0, [f, f], [f, f]);
        let p = predict(&c, Axis::X).unwrap();
        if (p.max_root_modulus - 1.0).abs() < 2e-4 {
            continue; // too slow either way for a short run
        }
        let tau = p.dominant_pole.time_constant_s / 0.001;
        let ticks = ((8.0 * tau) as u64).clamp(4000, 400_000);
        let r = envelope_ratio(&c, ticks);
        println!(
            "u = w = {f}: {} rho = {:.6} ratio {r:.3e}",
            p.verdict, p.max_root_modulus
        );
        match p.verdict {
            Verdict::Stable => {
                assert!(r < 0.5, "u=w={f}: predicted stable, ratio {r}");
                seen[0] = true;
            }
            Verdict::Unstable => {
                assert!(r > 2.0, "u=w={f}: predicted unstable, ratio {r}");
                seen[1] = true;
            }
            Verdict::Marginal => {}
        }
    }
    assert_eq!(seen, [true, true], "both sides of the margin covered");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]
    /// The probed state matrix of the per-tick code has the polynomial's roots as
    /// eigenvalues with random per-user uplink/downlink delays; the symmetric
    /// reduction's roots are among the general polynomial's.
    #[test]
    fn state_matrix_matches_polynomial(ke in 0.5..300.0f64, be in 0.0..20.0f64, k in 0.5..30.0f64,
                                       d in 1usize..3, u1 in 0usize..3, u2 in 0usize..3,
                                       w1 in 0usize..3, w2 in 0usize..3) {
        let c = cfg(0.01, d, ke, be, k, [u1, u2], [w1, w2]);
        let eig = state_eigenvalues(&c, 0).unwrap().unwrap();
        let mut roots = char_poly_general(&c, Axis::X).unwrap().roots();
        roots.push(Complex::new(1.0, 0.0));
        roots.push(Complex::new(1.0, 0.0));
        let mut used = vec![false; eig.len()];
        // Exact zero roots (delay states) form defective blocks whose computed
        // eigenvalues scatter by ~eps^(1/m), m up to ~12 here: checked by size.
        for r in roots.iter().filter(|r| r.norm() > 0.1) {
            let (bi, bd) = eig.iter().enumerate().filter(|(i, _)| !used[*i])
                .map(|(i, e)| (i, (e - r).norm())).fold((usize::MAX, f64::INFINITY), |a, x| if x.1 < a.1 { x } else { a });
            prop_assert!(bd < 1e-5, "root {} has no eigenvalue (nearest {})", r, bd);
            used[bi] = true;
        }
        for (i, e) in eig.iter().enumerate() {
            if !used[i] {
                prop_assert!(e.norm() < 0.15, "extra eigenvalue {} is not a delay-state zero", e);
            }
        }
        let s = cfg(0.01, d, ke, be, k, [u1, u1], [w1, w1]);
        let general = char_poly_general(&s, Axis::X).unwrap().roots();
        for r in char_poly(&s, Axis::X).unwrap().roots().iter().filter(|r| r.norm() > 1e-3) {
            let nearest = general.iter().map(|g| (g - r).norm()).fold(f64::INFINITY, f64::min);
            prop_assert!(nearest < 1e-5, "symmetric root {} not in the general polynomial", r);
        }
    }
}
