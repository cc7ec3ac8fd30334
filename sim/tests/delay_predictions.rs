//! Predictions at the delays real networks have (issue #14): the verdict stays
//! exact at 10 to 1000 ticks, and agrees with the roots away from the marginal band.

use proptest::prelude::*;
use sim::lti::Poly;
use sim::netloop::charpoly::char_poly;
use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};
use sim::predict::predict;
use sim::stability::decide::decide_winding;
use sim::stability::jury_checked::jury_verdict_checked;
use sim::stability::{decide, jury, Method, Verdict, MARGINAL_TOL};

fn cfg(t: f64, d: usize, ke: f64, be: f64, k: f64, b: f64) -> LoopConfig {
    LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), t, d, ke, be, k, b, 1.0)
}

/// The thesis point (k = 10, Ke = 1, be = 17, T = 0.01) is stable at d = 12..100;
/// the old f64 table called every one of them unstable.
#[test]
fn thesis_point_stable_at_d_12_to_100() {
    let mut old_table_wrong = 0;
    for d in 12..=100 {
        let p = predict(&cfg(0.01, d, 1.0, 17.0, 10.0, 0.0), Axis::X).unwrap();
        assert_eq!(p.verdict, Verdict::Stable, "d={d}: {:?}", p.decision);
        assert_eq!(p.roots_verdict, Verdict::Stable, "d={d}");
        old_table_wrong += usize::from(p.jury.verdict != Verdict::Stable);
    }
    println!("old f64 Jury table wrong at {old_table_wrong} of 89 delays");
    assert!(
        old_table_wrong > 0,
        "the fixture no longer exercises the old failure"
    );
}

/// `run`'s design (k = 10, Ke = 1050, be = 30, T = 1 ms): stable at d = 25
/// (ρ = 0.99936), unstable at d = 30 (ρ = 1.00177), as the roots say.
#[test]
fn runs_design_margin_is_between_25_and_30() {
    let p = predict(&cfg(0.001, 25, 1050.0, 30.0, 10.0, 0.0), Axis::X).unwrap();
    assert_eq!(p.verdict, Verdict::Stable, "{:?}", p.decision);
    assert!(
        (p.max_root_modulus - 0.99936).abs() < 1e-5,
        "{}",
        p.max_root_modulus
    );
    let [lo, hi] = p.rho_certified.expect("bracket");
    assert!(lo <= p.max_root_modulus && p.max_root_modulus < hi && hi < 1.0);
    let q = predict(&cfg(0.001, 30, 1050.0, 30.0, 10.0, 0.0), Axis::X).unwrap();
    assert_eq!(q.verdict, Verdict::Unstable, "{:?}", q.decision);
    assert!(
        (q.max_root_modulus - 1.00177).abs() < 1e-5,
        "{}",
        q.max_root_modulus
    );
    for d in [12, 20] {
        let p = predict(&cfg(0.001, d, 1050.0, 30.0, 10.0, 0.0), Axis::X).unwrap();
        assert_eq!(p.verdict, Verdict::Stable, "d={d}");
    }
}

/// The issue's k = 30, Ke = 1, be = 5 or 10 (T = 10 ms) at d = 12, 20, 30, 50.
#[test]
fn issue_k30_points_follow_their_roots() {
    for be in [5.0, 10.0] {
        for d in [12, 20, 30, 50] {
            let p = predict(&cfg(0.01, d, 1.0, be, 30.0, 0.0), Axis::X).unwrap();
            assert_eq!(
                p.verdict, p.roots_verdict,
                "be={be} d={d} ρ={}",
                p.max_root_modulus
            );
            assert_ne!(p.verdict, Verdict::Marginal);
        }
    }
}

/// At the highest delay the project allows the decision is still made (and is not
/// a constant: one stable, one unstable coupling).
#[test]
fn decides_at_1000_ticks() {
    let stable = char_poly(&cfg(0.001, 1000, 1.0, 17.0, 10.0, 0.0), Axis::X).unwrap();
    let unstable = char_poly(&cfg(0.001, 1000, 1050.0, 30.0, 10.0, 0.0), Axis::X).unwrap();
    let a = decide(stable.coeffs());
    let b = decide(unstable.coeffs());
    println!("d=1000: {:?} / {:?}", a.verdict, b.verdict);
    assert_eq!(a.method, Method::Winding);
    assert_eq!(a.verdict, Verdict::Stable, "{a:?}");
    assert_eq!(b.verdict, Verdict::Unstable, "{b:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Random (Ke, be, k, b, d ≤ 200, T): the verdict equals the verdict of the
    /// roots (companion matrix, an independent computation) away from the band
    /// |ρ − 1| ≤ 1e-6; the certified bracket contains the roots' ρ.
    #[test]
    fn verdict_matches_root_radius(ke in 0.1f64..1500.0, be in 0.0f64..40.0, k in 0.5f64..60.0,
                                   b in prop_oneof![Just(0.0), 0.0f64..2.0], d in 1usize..=200,
                                   t in prop_oneof![Just(0.001), Just(0.01), 0.0005f64..0.02]) {
        let c = cfg(t, d, ke, be, k, b);
        let p = predict(&c, Axis::X).unwrap();
        let rho = p.max_root_modulus;
        prop_assume!((rho - 1.0).abs() > 1e-6);
        let want = if rho < 1.0 { Verdict::Stable } else { Verdict::Unstable };
        prop_assert_eq!(p.verdict, want, "ρ = {} {:?}", rho, p.decision);
        if let Some([lo, hi]) = p.rho_certified {
            prop_assert!(lo <= rho * (1.0 + 1e-9) && rho < hi * (1.0 + 1e-9), "{} {} {}", lo, rho, hi);
        }
    }

    /// The checked table and the winding count never disagree where both decide.
    #[test]
    fn checked_jury_agrees_with_winding(ke in 0.0f64..1400.0, be in 0.0f64..25.0,
                                        k in 0.5f64..60.0, d in 1usize..=12) {
        let p = char_poly(&cfg(0.01, d, ke, be, k, 0.0), Axis::X).unwrap();
        if let Some(v) = jury_verdict_checked(p.coeffs(), MARGINAL_TOL) {
            let w = decide_winding(p.coeffs(), MARGINAL_TOL).verdict;
            prop_assert!(w == v || w == Verdict::Marginal, "Ke={} be={} k={} d={}: {:?} vs {:?}", ke, be, k, d, v, w);
            // The plain table (no rescaling, no error bound) is trusted at d = 1 only:
            // from d ≈ 9 its rows underflow or overflow.
            if d == 1 {
                prop_assert_eq!(jury(&Poly::new(p.coeffs().to_vec())).verdict, v);
            }
        }
    }
}
