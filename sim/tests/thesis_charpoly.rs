//! Golden tests against the thesis's printed characteristic polynomials (4-51),
//! (4-70) and (4-72). Each test prints the thesis number beside ours.

use sim::lti::Poly;
use sim::netloop::charpoly::{char_poly_general, char_poly_symmetric};
use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};

fn cfg(ke: f64, be: f64, k: f64, b: f64, ks: f64) -> LoopConfig {
    LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), 0.01, 1, ke, be, k, b, ks)
}

/// (4-51), descending, as printed.
use sim::netloop::thesis_printed::eq_4_51 as thesis_4_51;

fn compare(label: &str, ours: &[f64], thesis: &[f64], tol: f64) {
    assert_eq!(ours.len(), thesis.len(), "{label}: degree");
    let scale = thesis.iter().map(|c| c.abs()).fold(0.0, f64::max);
    for (i, (o, t)) in ours.iter().zip(thesis).enumerate() {
        let rel = (o - t).abs() / scale;
        println!(
            "{label} z^{}: thesis {t:+.10e} ours {o:+.10e} rel {rel:.2e}",
            ours.len() - 1 - i
        );
        assert!(
            rel <= tol,
            "{label} coefficient z^{}: thesis {t} ours {o} rel {rel}",
            ours.len() - 1 - i
        );
    }
}

#[test]
fn reproduces_4_51_to_1e_6() {
    for &(ke, be, k, ks) in &[
        (1.0, 17.0, 1.0, 1.0),
        (322.0, 0.0, 1.0, 1.0),
        (1.0, 14.8, 30.0, 1.0),
        (400.0, 20.0, 5.0, 2.0),
        (0.0, 0.0, 1.0, 1.0),
    ] {
        let p = char_poly_symmetric(&cfg(ke, be, k, 0.0, ks), Axis::X).unwrap();
        compare(
            &format!("(4-51) Ke={ke} be={be} k={k} Ks={ks}"),
            &p.descending(),
            &thesis_4_51(ke, be, k, ks),
            1e-6,
        );
    }
}

/// (4-72): G_1(z)/T as printed (5 significant digits), except for one digit typo:
/// the z² constant is printed −0.9567; it is −0.09567 = −2·p₁p₂ of the plant poles,
/// the same constant as (4-51)'s −0.095669777 (see `the_4_72_z2_constant_is_a_typo`).
fn thesis_4_72(ke: f64, be: f64, k: f64, b: f64, ks: f64) -> [f64; 6] {
    let t = 0.01;
    [
        2.0,
        0.14051 * ks * (t * k + b) * (ke * t + be) - 4.0767,
        0.14051 * ks * t * (be * k + ke * b) + 0.28102 * ks * ke * t * t * k + 2.1723,
        -0.14051 * ks * be * (2.0 * b + t * k) + 0.14051 * ks * ke * t * (t * k - b) - 0.09567,
        -0.14051 * ks * t * (ke * b + be * k),
        0.14051 * ks * be * b,
    ]
}

#[test]
fn reproduces_4_72_to_its_printed_digits() {
    for &(ke, be, k, b) in &[
        (1.0, 13.6, 1.0, 0.5),
        (31.0, 8.9, 0.05, 0.05),
        (2.0, 0.3, 1.0, 20.0),
        (0.0, 15.3, 30.0, 0.05),
    ] {
        let p = char_poly_symmetric(&cfg(ke, be, k, b, 1.0), Axis::X).unwrap();
        // The thesis prints 5 significant digits: 1e-4 relative to the largest coefficient.
        compare(
            &format!("(4-72) Ke={ke} be={be} k={k} b={b}"),
            &p.descending(),
            &thesis_4_72(ke, be, k, b, 1.0),
            1e-4,
        );
    }
}

#[test]
fn the_4_72_z2_constant_is_a_typo() {
    // With Ke = be = 0 the z² coefficient is the plant-only constant.
    let p = char_poly_symmetric(&cfg(0.0, 0.0, 1.0, 0.5, 1.0), Axis::X).unwrap();
    let z2 = p.descending()[3];
    println!("(4-72) z² constant: printed -0.9567, (4-51) gives -0.095669777, ours {z2:.9}");
    assert!((z2 + 0.095669777).abs() < 1e-8);
    assert!((z2 + 0.9567).abs() > 0.8);
}

/// (4-70) is (4-72)'s G_1/T times (z − 1)² (the unit-ramp input's double pole).
/// As printed it has digit typos; this test shows each one.
#[test]
fn the_4_70_denominator_is_4_72_times_ramp_poles_and_its_typos() {
    let (ke, be, k, b, ks, t) = (1.0, 13.6, 1.0, 0.5, 1.0, 0.01);
    let p = char_poly_symmetric(&cfg(ke, be, k, b, ks), Axis::X).unwrap();
    let ours = p.mul(&Poly::linear_root(1.0).pow(2)).descending();
    let printed = [
        2.0,
        0.14051 * ks * (t * k + b) * (ke * t + be) - 8.0767,
        -0.14051 * ks * t * (be * k + ke * b) - 0.28102 * ks * be * b + 12.326,
        -0.14051 * ks * be * (2.0 * t * k + b) - 0.28012 * ks * ke * t * (t * k + b) - 8.517,
        0.28102 * ks * t * (be * k + ke * b) + 0.56204 * ks * be * b + 2.3637,
        // printed −0.9567: the same digit typo as in (4-72); −0.09567 used here.
        0.1405 * ks * (ke * t * (t * k + b) + be * (t * k - b)) - 0.09567,
        -0.14051 * ks * (ke * t * b + be * (t * k + 2.0 * b)),
        0.14051 * ks * be * b,
    ];
    let scale = printed.iter().map(|c| c.abs()).fold(0.0, f64::max);
    let mut off = Vec::new();
    for (i, (o, t)) in ours.iter().zip(&printed).enumerate() {
        let rel = (o - t).abs() / scale;
        println!(
            "(4-70) z^{}: printed {t:+.6e} ours {o:+.6e} rel {rel:.2e}",
            7 - i
        );
        if rel > 1e-3 {
            off.push(7 - i);
        }
    }
    // With the −0.09567 correction every coefficient agrees to the printed digits.
    println!("(4-70) coefficients that differ beyond the printed digits: {off:?}");
    assert!(off.is_empty(), "{off:?}");
}

#[test]
fn general_polynomial_factors_into_symmetric_times_common_mode() {
    // P_general = d(z) · z^d · P_sym for a symmetric loop.
    for d in 1..=3 {
        let mut c = cfg(5.0, 12.0, 10.0, 0.0, 1.0);
        c.delays = [d, d];
        let g = char_poly_general(&c, Axis::X).unwrap();
        let s = char_poly_symmetric(&c, Axis::X).unwrap();
        let plant = sim::netloop::charpoly::discrete_plant(&c.plants[0], Axis::X, 0.01).unwrap();
        let expect = s.mul(&plant.den).shift(d);
        let expect = expect.scale(2.0 / expect.leading());
        assert_eq!(g.degree(), expect.degree());
        for (a, b) in g.coeffs().iter().zip(expect.coeffs()) {
            assert!(
                (a - b).abs() < 1e-12 * expect.l1_norm(),
                "d={d}: {a} vs {b}"
            );
        }
    }
}

/// The numbers docs/model.md quotes for the ZOH x plant and D(1).
#[test]
fn discrete_thesis_x_plant_and_d_at_1() {
    let g =
        sim::netloop::charpoly::discrete_plant(&PlantSpec::Thesis(Axis::X), Axis::X, 0.01).unwrap();
    assert_eq!(g.z_minus_1, 1);
    let c = g.num.coeffs()[0] / g.den.leading();
    let mut poles: Vec<f64> = g.den.roots().iter().map(|r| r.re).collect();
    poles.sort_by(|a, b| b.partial_cmp(a).unwrap());
    let p = char_poly_symmetric(&cfg(1.0, 0.0, 1.0, 0.0, 1.0), Axis::X).unwrap();
    println!(
        "c' = {c:.7}, poles {:.6} {:.6}, D(1)/(Ks k Ke) = {:.8e}",
        poles[0],
        poles[1],
        p.eval(1.0)
    );
    assert!((c - 0.0702548).abs() < 5e-8);
    assert!((poles[0] - 0.990017).abs() < 5e-7 && (poles[1] - 0.048317).abs() < 5e-7);
    assert!((p.eval(1.0) - 5.6203873e-5).abs() < 1e-12);
}

/// The power series `Σ c_n z^{-n}` of `num(z)/den(z)` (descending coefficients,
/// `deg num ≤ deg den`), first `n` terms: the sequence whose z-transform it is.
fn series(num: &[f64], den: &[f64], n: usize) -> Vec<f64> {
    let m = den.len() - 1;
    let mut nn = vec![0.0; m + 1 - num.len()];
    nn.extend_from_slice(num);
    let mut c: Vec<f64> = Vec::with_capacity(n);
    for i in 0..n {
        let mut v = if i <= m { nn[i] } else { 0.0 };
        for k in 1..=m.min(i) {
            v -= den[k] * c[i - k];
        }
        c.push(v / den[0]);
    }
    c
}

/// (4-54), as printed: `C_1(z)` for the unit step `R_1 = z/(z − 1)` (and
/// `R_2 = −R_1`) at k = 1, T = 0.01 s; `(num, den)` descending.
fn thesis_4_54(ke: f64, be: f64) -> (Vec<f64>, Vec<f64>) {
    let num = [
        ke + 100.0 * be,
        2.0 * ke + 100.0 * be,
        ke - 100.0 * be,
        -100.0 * be,
        0.0,
    ]
    .map(|c| 0.175637 * c);
    let den = [
        0.25e5,
        -0.75948e5 + 0.175637 * (100.0 * be + ke),
        0.781126e5 + 0.1756371 * ke,
        -0.35127e2 * be - 0.1756371 * ke - 0.2835e5,
        -0.1756371 * ke + 0.119587e4,
        17.563710 * be,
    ];
    (num.to_vec(), den.to_vec())
}

/// (4-54) is the loop's step response: `C_1(z) = z·Q(z) / ((z − 1)·P(z))`, with P the
/// raw (4-51) and `Q = 2·Ks·k·T·((be + T·Ke) z − be)·(z + 1)²·c'` its coupling term
/// (the printed bracket is `100·((be + 0.01 Ke) z − be)(z + 1)²` expanded, and
/// 0.175637 = 12 500 · 2 · 0.01 · c'). Checked two ways:
/// * our rational function, from the same plant, equals the offline simulation's
///   `C_1` (the code every run executes) to 1e-9 N over 400 ticks (the long
///   division's own rounding: 1.4e-10 N measured);
/// * its coefficients, scaled to the printed leading 0.25·10⁵, equal the printed ones
///   to 1e-5 of the largest, except one digit: D1's z⁴ constant is printed
///   −0.75948·10⁵ where (z − 1)·(4-51)·12 500 gives −0.7595835·10⁵ (75 958 printed as
///   75 948; 1.3e-4 off). The printed digits cannot be checked by simulating them: the
///   slow mode at 0.9995 makes the series hypersensitive to 5-digit rounding (the
///   printed D1, typo included, has zeros at 1.018 ± 0.065j and diverges).
#[test]
fn reproduces_4_54_as_the_step_response() {
    use sim::netloop::charpoly::{char_poly_symmetric_raw, discrete_plant};
    for &(ke, be) in &[(1.0, 17.0), (322.0, 0.0), (50.0, 5.0)] {
        let c = cfg(ke, be, 1.0, 0.0, 1.0);
        let tr = sim::netloop::simulate(&c, 400).unwrap();
        let run: Vec<f64> = tr.server.iter().map(|r| r.c1[0]).collect();
        // Ours: z·Q / ((z − 1)·P).
        let p = char_poly_symmetric_raw(&c, Axis::X).unwrap();
        let g = discrete_plant(&c.plants[0], Axis::X, c.period_s).unwrap();
        let t = c.period_s;
        let q = Poly::new(vec![-be, be + t * ke])
            .mul(&Poly::new(vec![1.0, 2.0, 1.0]))
            .mul(&g.num)
            .scale(2.0 * c.ks * c.ve.k * t)
            .mul(&Poly::new(vec![0.0, 1.0]));
        let den = p.mul(&Poly::new(vec![-1.0, 1.0]));
        let ours = series(&q.descending(), &den.descending(), 400);
        let err = ours
            .iter()
            .zip(&run)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!("(4-54) Ke={ke} be={be}: ours vs the run: max |ΔC1| = {err:.2e} N");
        assert!(err < 1e-9, "Ke={ke} be={be}: {err}");
        // Coefficients against the printed ones, at the printed scale.
        let s = 0.25e5 / den.leading();
        let (num, mut pden) = thesis_4_54(ke, be);
        let (qd, dd) = (q.scale(s).descending(), den.scale(s).descending());
        compare(&format!("(4-54) N1 Ke={ke} be={be}"), &qd, &num, 1e-5);
        let off = |printed: &[f64]| {
            let scale = printed.iter().map(|c| c.abs()).fold(0.0, f64::max);
            (dd[1] - printed[1]).abs() / scale
        };
        assert!(
            off(&pden) > 1e-4,
            "the z^4 typo should show: {}",
            off(&pden)
        );
        pden[1] += -0.7595835e5 - -0.75948e5;
        compare(
            &format!("(4-54) D1 Ke={ke} be={be} (z^4 corrected)"),
            &dd,
            &pden,
            1e-5,
        );
    }
}
