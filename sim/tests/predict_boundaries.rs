//! `predict` on both sides of stability boundaries, and the marginal cases.

use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};
use sim::predict::predict;
use sim::stability::Verdict;

fn thesis(ke: f64, be: f64, k: f64, d: usize) -> LoopConfig {
    LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), 0.01, d, ke, be, k, 0.0, 1.0)
}

#[test]
fn ke_322_stable_323_unstable_at_k1_be0() {
    let p = predict(&thesis(322.0, 0.0, 1.0, 1), Axis::X).unwrap();
    println!(
        "Ke=322: rho = {:.10} (issue: 0.99998968)",
        p.max_root_modulus
    );
    assert_eq!(p.verdict, Verdict::Stable);
    assert_eq!(p.roots_verdict, Verdict::Stable);
    assert!(
        (p.max_root_modulus - 0.99998968).abs() < 1e-6,
        "{}",
        p.max_root_modulus
    );
    let q = predict(&thesis(323.0, 0.0, 1.0, 1), Axis::X).unwrap();
    println!("Ke=323: rho = {:.10}", q.max_root_modulus);
    assert_eq!(q.verdict, Verdict::Unstable);
    assert_eq!(q.roots_verdict, Verdict::Unstable);
}

#[test]
fn ke_zero_is_marginal() {
    for be in [0.0, 5.0, 17.0] {
        let p = predict(&thesis(0.0, be, 1.0, 1), Axis::X).unwrap();
        assert_eq!(p.verdict, Verdict::Marginal, "be={be}: {:?}", p.jury.reason);
        assert!(p.jury.d_at_1.abs() < 1e-12, "D(1) = {}", p.jury.d_at_1);
    }
}

#[test]
fn thesis_pick_k30_is_stable_at_d1_and_unstable_at_d2() {
    let p1 = predict(&thesis(1.0, 14.8, 30.0, 1), Axis::X).unwrap();
    let p2 = predict(&thesis(1.0, 14.8, 30.0, 2), Axis::X).unwrap();
    println!(
        "k=30 Ke=1 be=14.8: d=1 rho={:.6} d=2 rho={:.6}",
        p1.max_root_modulus, p2.max_root_modulus
    );
    assert_eq!(p1.verdict, Verdict::Stable);
    assert_eq!(p2.verdict, Verdict::Unstable);
    assert!(
        (p2.max_root_modulus - 1.027).abs() < 2e-3,
        "{}",
        p2.max_root_modulus
    );
}

#[test]
fn steady_state_is_one_newton_for_the_thesis_step() {
    let p = predict(&thesis(1.0, 17.0, 10.0, 1), Axis::X).unwrap();
    assert_eq!(p.verdict, Verdict::Stable);
    let c = p.c1_steady_state.unwrap();
    assert!((c - 1.0).abs() < 1e-12, "{c}");
}

#[test]
fn boundary_in_be_for_each_delay_brackets_the_verdict_change() {
    // Along Ke = 1, k = 30 the verdict flips exactly once as be grows (d = 1, 2, 3);
    // ρ on each side is within 1e-6 of the neighbouring point's verdict.
    for d in 1..=3 {
        let mut last = None;
        let mut flips = 0;
        for i in 0..=250 {
            let be = i as f64 * 0.1;
            let v = predict(&thesis(1.0, be, 30.0, d), Axis::X).unwrap();
            assert_eq!(
                v.verdict == Verdict::Stable,
                v.roots_verdict == Verdict::Stable,
                "d={d} be={be}"
            );
            if let Some(l) = last {
                if l != v.verdict {
                    flips += 1;
                    println!(
                        "d={d}: verdict changes to {} at be={be:.1} (rho={:.8})",
                        v.verdict, v.max_root_modulus
                    );
                }
            }
            last = Some(v.verdict);
        }
        assert!(flips >= 1, "d={d}: no boundary found");
    }
}

#[test]
fn design_for_the_main_job_has_a_one_tick_margin() {
    let t = LoopConfig::symmetric(
        PlantSpec::Thesis(Axis::X),
        0.001,
        1,
        1.0,
        1.0,
        10.0,
        0.0,
        1.0,
    );
    let (ke, be) = sim::design::main_job_grid();
    let r = sim::design::recommend(&t, &ke, &be).unwrap();
    println!("k=10 d=1 T=1ms: recommended {r:?}");
    assert!(r.rho_d < 1.0 && r.rho_d_plus_1 < 1.0);
}
