//! Tests of the realized rate: on the nominal schedule it is the predicted ρ; the
//! schedule, not the config, decides it; a jittered schedule can realize a growing loop
//! that the nominal prediction calls stable; an asymmetric schedule shows the bias mode.

use super::*;
use crate::netloop::jitter::{JitterDist, JitterPolicy, TickJitter};
use crate::netloop::offline::simulate;
use crate::plant::{Axis, PlantSpec};
use crate::predict::predict;

fn thesis(k: f64, ke: f64, be: f64, d: usize) -> LoopConfig {
    LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), 0.01, d, ke, be, k, 0.0, 1.0)
}

fn predicted(cfg: &LoopConfig) -> f64 {
    predict(cfg, Axis::X).unwrap().max_root_modulus
}

fn nominal_realized(cfg: &LoopConfig, ticks: u64) -> RealizedRate {
    realized_rate(cfg, &Schedule::nominal(cfg, ticks), 0).unwrap()
}

/// On the nominal schedule the realized ρ is the predicted ρ to 1e-6 (issue #15), on
/// both sides of the boundary and at several delays, with no bias mode (the symmetric
/// loop cancels the z = 1 modes in C).
#[test]
fn nominal_schedule_realizes_the_predicted_rho() {
    for (k, ke, be, d) in [
        (30.0, 1.0, 14.8, 1), // stable, ρ = 0.999330, beside a 0.998756 mode
        (30.0, 1.0, 15.0, 1), // unstable, ρ = 1.00325
        (30.0, 1.0, 12.0, 3), // d = 3
        (10.0, 1.0, 17.0, 1), // the thesis point
        (30.0, 39.0, 3.1, 2), // design --k 30's pick, fast decay
    ] {
        let cfg = thesis(k, ke, be, d);
        let r = nominal_realized(&cfg, 3000);
        let p = predicted(&cfg);
        assert!(
            (r.rho_per_tick - p).abs() < 1e-6,
            "k={k} Ke={ke} be={be} d={d}: realized {} predicted {p} ({r:?})",
            r.rho_per_tick
        );
        assert_eq!(r.bias_n_per_n, None, "{r:?}");
        assert!(r.fit_residual < 1e-6, "{r:?}");
    }
}

/// The schedule decides, not the config: a d = 1 config replayed on a 2-tick schedule
/// realizes the d = 2 loop's ρ (and the verdict flips across the boundary at be = 14.8).
#[test]
fn the_schedule_decides_the_realized_rate() {
    let c1 = thesis(30.0, 1.0, 14.8, 1);
    let c2 = thesis(30.0, 1.0, 14.8, 2);
    let r = realized_rate(&c1, &Schedule::nominal(&c2, 3000), 0).unwrap();
    assert!((r.rho_per_tick - predicted(&c2)).abs() < 1e-6, "{r:?}");
    assert!(predicted(&c1) < 1.0 && r.rho_per_tick > 1.0);
}

fn jittered(mut cfg: LoopConfig, ticks: u64) -> (LoopConfig, Schedule) {
    cfg.jitter = Some(TickJitter {
        dist: JitterDist::Uniform { max_ticks: 3 },
        seed: 1,
        policy: JitterPolicy::HoldLast,
    });
    let tr = simulate(&cfg, ticks).unwrap();
    let sched = Schedule::from_rows(&tr.user1, &tr.user2, &tr.server);
    (cfg, sched)
}

/// A jittered schedule (uniform 0..3 extra ticks, hold-last, no playout) is time-varying:
/// the rate comes from the Lyapunov path, an estimate. At k = 30, Ke = 1, be = 14.8 the
/// response decays (its slow mode near the nominal 0.99933 is under-weighted by the
/// per-tick change, so the estimate reads faster) and then settles at a constant
/// offset: the z = 1 mode that the symmetric loop cancels, reported as the bias
/// (marginal in that direction), not as growth.
#[test]
fn a_jittered_schedule_decays_and_leaves_a_bias() {
    let (cfg, sched) = jittered(thesis(30.0, 1.0, 14.8, 1), 20000);
    let r = realized_rate(&cfg, &sched, 0).unwrap();
    assert!(r.method.starts_with("time-varying"), "{r:?}");
    assert!(!r.time_invariant);
    assert!(r.rho_per_tick < 1.0, "{r:?}");
    let bias = r.bias_n_per_n.expect("jitter leaves a bias");
    // The impulse at tick 0 settles at such an offset too (the reported one is the
    // worst-rate impulse's).
    let h = impulse_response(&cfg, &sched, 0).unwrap();
    assert!(h[h.len() - 1].abs() > 1e-3 && bias.abs() > 1e-3, "{r:?}");
}

/// Unequal constant delays keep the schedule time-invariant: the pencil path, an exact
/// rate that is a root of the general polynomial, and no bias (constant delays still
/// cancel the z = 1 mode in C). The general polynomial's largest root here (0.990) is the
/// devices' common-mode plant pole, which the antisymmetric impulse does not excite.
#[test]
fn unequal_constant_delays_are_exact() {
    let mut cfg = thesis(30.0, 39.0, 3.1, 1);
    cfg.delays = [1, 2];
    let r = nominal_realized(&cfg, 3000);
    assert!(r.method.starts_with("time-invariant"), "{r:?}");
    let p = predict(&cfg, Axis::X).unwrap();
    assert!(
        p.roots
            .iter()
            .any(|z| ((z[0] * z[0] + z[1] * z[1]).sqrt() - r.rho_per_tick).abs() < 1e-6),
        "{r:?} {:?}",
        p.roots
    );
    assert_eq!(r.bias_n_per_n, None, "{r:?}");
}

/// Bad axis and too short a run are errors, not panics.
#[test]
fn errors_are_typed() {
    let cfg = thesis(30.0, 1.0, 14.8, 1);
    assert_eq!(
        realized_rate(&cfg, &Schedule::nominal(&cfg, 100), 3).unwrap_err(),
        RealizedError::BadAxis(3)
    );
    assert!(matches!(
        realized_rate(&cfg, &Schedule::nominal(&cfg, 10), 0).unwrap_err(),
        RealizedError::TooShort(_)
    ));
}

/// Across the flagship's be range and on runs long enough that the fit window is the
/// longest one (6000 ticks), the realized rate is still the predicted one: a 4000-tick
/// window once buried the fast modes below the rank tolerance (be = 13.6 and 14.0 were
/// 9.1e-6 and 1.8e-5 off) and a growing response normalised by a peak after the
/// window lost its mode (be = 15.2 read 1.01 too low).
#[test]
fn long_runs_across_the_flagship_range_realize_the_predicted_rho() {
    for ticks in [3000u64, 6000] {
        for be in [11.6, 12.0, 12.6, 13.0, 13.6, 14.0, 14.4, 14.8, 15.2, 15.6] {
            let cfg = thesis(30.0, 1.0, be, 1);
            let r = nominal_realized(&cfg, ticks);
            let p = predicted(&cfg);
            assert!(
                (r.rho_per_tick - p).abs() < 1e-6,
                "ticks {ticks} be {be}: realized {} predicted {p} ({r:?})",
                r.rho_per_tick
            );
        }
    }
}
