//! Property tests of the analysis: Jury vs roots, c2d vs analytic results, the
//! spring-VE invariance, and polynomial roots vs state-matrix eigenvalues.

use nalgebra::Complex;
use proptest::prelude::*;
use sim::lti::{c2d_backward, c2d_zoh, Poly, Tf};
use sim::netloop::charpoly::{char_poly_general, char_poly_symmetric};
use sim::netloop::state_matrix::state_eigenvalues;
use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};
use sim::stability::{jury, Verdict};

fn roots_strategy(outside: bool) -> impl Strategy<Value = Vec<Complex<f64>>> {
    let pairs = prop::collection::vec((0.0..0.97f64, 0.0..std::f64::consts::PI), 0..3);
    let reals = prop::collection::vec(-0.97..0.97f64, 1..4);
    let bad = (1.03..2.0f64, 0.0..std::f64::consts::PI);
    (pairs, reals, bad).prop_map(move |(pairs, reals, bad)| {
        let mut r: Vec<Complex<f64>> = reals.iter().map(|&x| Complex::new(x, 0.0)).collect();
        for (m, a) in pairs {
            r.push(Complex::from_polar(m, a));
            r.push(Complex::from_polar(m, -a));
        }
        if outside {
            r.push(Complex::from_polar(bad.0, bad.1));
            r.push(Complex::from_polar(bad.0, -bad.1));
        }
        r
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn jury_says_stable_for_roots_inside(r in roots_strategy(false), lead in 0.1..10.0f64) {
        let p = Poly::from_roots(&r).scale(lead);
        prop_assert_eq!(jury(&p).verdict, Verdict::Stable, "roots {:?}", r);
    }

    #[test]
    fn jury_says_unstable_for_a_root_outside(r in roots_strategy(true), lead in -10.0..-0.1f64) {
        let p = Poly::from_roots(&r).scale(lead);
        prop_assert_eq!(jury(&p).verdict, Verdict::Unstable, "roots {:?}", r);
    }

    #[test]
    fn zoh_of_two_real_poles_matches_partial_fractions(a in 0.1..50.0f64, gap in 0.5..300.0f64, t in 0.0005..0.02f64) {
        // G(s) = 1/((s+a)(s+b)): step response sampled -> analytic ZOH pulse TF.
        let b = a + gap;
        let g = c2d_zoh(&Tf::s(&[1.0], &[1.0, a + b, a * b]), t).unwrap();
        let (pa, pb) = ((-a * t).exp(), (-b * t).exp());
        // (1-z^-1) Z{1/(s(s+a)(s+b))} = 1/(ab) - 1/(a(b-a)) (z-1)/(z-pa) + 1/(b(b-a)) (z-1)/(z-pb)
        for w in [0.2f64, 1.0, 2.7] {
            let z = Complex::from_polar(1.0, w);
            let terms = [
                Complex::new(1.0 / (a * b), 0.0),
                -(z - 1.0) / (z - pa) * (1.0 / (a * (b - a))),
                (z - 1.0) / (z - pb) * (1.0 / (b * (b - a))),
            ];
            let expect = terms[0] + terms[1] + terms[2];
            // The reference sums terms far larger than their sum where both poles sit
            // near z = 1 (a = 0.1, b = 0.6, T = 0.5 ms: terms ~17, sum ~2e-7), so its
            // own rounding is ~eps times the terms: the bound allows that, and is
            // relative to the sum elsewhere.
            let scale: f64 = terms.iter().map(|c| c.norm()).sum();
            let tol = (1e-9 * expect.norm()).max(1e-13 * scale);
            let got = g.eval(z);
            prop_assert!((got - expect).norm() <= tol, "w={} got {} expect {} tol {}", w, got, expect, tol);
        }
    }

    #[test]
    fn backward_rectangular_is_the_substitution(k in 0.1..10.0f64, m in 0.01..5.0f64, bd in 0.0..5.0f64, t in 0.001..0.02f64) {
        let g = c2d_backward(&Tf::s(&[k], &[m, bd]), t);
        let z = Complex::new(0.3, 0.8);
        let s = (z - 1.0) / (z * t);
        let expect = Complex::new(k, 0.0) / (s * m + bd);
        prop_assert!((g.eval(z) - expect).norm() < 1e-9 * expect.norm());
    }

    #[test]
    fn spring_stability_depends_only_on_ks_k_products(ks in 0.2..3.0f64, k in 0.5..40.0f64, ke in 0.0..500.0f64, be in 0.0..25.0f64, alpha in 0.2..5.0f64) {
        let a = LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), 0.01, 1, ke, be, k, 0.0, ks);
        let b = LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), 0.01, 1, ke, be, k / alpha, 0.0, ks * alpha);
        let pa = char_poly_symmetric(&a, Axis::X).unwrap();
        let pb = char_poly_symmetric(&b, Axis::X).unwrap();
        for (x, y) in pa.coeffs().iter().zip(pb.coeffs()) {
            prop_assert!((x - y).abs() <= 1e-12 * pa.l1_norm());
        }
        prop_assert_eq!(jury(&pa).verdict, jury(&pb).verdict);
    }

    #[test]
    fn state_matrix_eigenvalues_are_the_polynomial_roots(
        ke in 0.5..300.0f64, be in 0.0..20.0f64, k in 0.5..30.0f64, b in prop_oneof![Just(0.0), 0.01..5.0f64],
        d21 in 1usize..4, d12 in 1usize..4, plant in prop_oneof![Just("thesis-x"), Just("first-order:1,0.5,2")]
    ) {
        let mut c = LoopConfig::symmetric(PlantSpec::parse(plant).unwrap(), 0.01, 1, ke, be, k, b, 1.0);
        c.delays = [d21, d12];
        let eig = state_eigenvalues(&c, 0).unwrap().unwrap();
        let mut roots = char_poly_general(&c, Axis::X).unwrap().roots();
        // Structural modes at z = 1 (see netloop::charpoly): the coupling-sum
        // integrator always; the VE offset mode when the plant has a zero at s = 0.
        roots.push(Complex::new(1.0, 0.0));
        if plant.starts_with("thesis") {
            roots.push(Complex::new(1.0, 0.0));
        }
        let mut used = vec![false; eig.len()];
        // Exact zero roots (delay states) form defective blocks whose computed
        // eigenvalues scatter by ~eps^(1/m); they are checked by count below.
        for r in roots.iter().filter(|r| r.norm() > 1e-3) {
            let (bi, bd) = eig.iter().enumerate().filter(|(i, _)| !used[*i])
                .map(|(i, e)| (i, (e - r).norm())).fold((usize::MAX, f64::INFINITY), |a, x| if x.1 < a.1 { x } else { a });
            prop_assert!(bd < 1e-5, "root {} has no eigenvalue (nearest {})", r, bd);
            used[bi] = true;
        }
        for (i, e) in eig.iter().enumerate() {
            if !used[i] {
                prop_assert!(e.norm() < 1e-2, "extra eigenvalue {} is not a delay-state zero", e);
            }
        }
    }
}

/// Regression (found by the property test at 6000 cases): nalgebra's unbalanced
/// eigen solver returned NaN for this badly scaled loop; the balanced solver does not.
#[test]
fn state_matrix_eigenvalues_are_finite_for_a_badly_scaled_loop() {
    let mut c = LoopConfig::symmetric(
        PlantSpec::parse("thesis-x").unwrap(),
        0.01,
        1,
        33.978376298475915,
        2.095774988169314,
        17.491906066191714,
        0.0,
        1.0,
    );
    c.delays = [1, 3];
    let eig = state_eigenvalues(&c, 0).unwrap().unwrap();
    assert!(
        eig.iter().all(|e| e.re.is_finite() && e.im.is_finite()),
        "{eig:?}"
    );
    let near_one = eig
        .iter()
        .filter(|e| (*e - Complex::new(1.0, 0.0)).norm() < 1e-5)
        .count();
    assert_eq!(near_one, 2, "two structural modes at z = 1: {eig:?}");
}
