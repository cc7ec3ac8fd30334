//! Unit tests of the classifier on synthetic signals, each with a known answer;
//! every class appears as the right answer somewhere, so a constant classifier fails.

use super::*;

fn input<'a>(c1: &'a [f64], cl: &'a [bool], tau: f64) -> ClassifyInput<'a> {
    ClassifyInput {
        c1,
        clamped: cl,
        period_s: 0.01,
        steady_state_n: Some(1.0),
        dominant_freq_rad_s: 3.0,
        predicted_time_constant_s: tau,
        input_settled_tick: Some(0),
    }
}

fn ms(mut i: ClassifyInput<'_>) -> ClassifyInput<'_> {
    i.period_s = 0.001;
    i
}

#[test]
fn decaying_oscillation_converges_with_its_evidence() {
    let c: Vec<f64> = (0..2000)
        .map(|n| 1.0 + (-0.5 * n as f64 * 0.01).exp() * (3.0 * n as f64 * 0.01).cos())
        .collect();
    let cl = vec![false; c.len()];
    let r = classify(input(&c, &cl, 2.0));
    assert_eq!(r.observed, Observed::Converging, "{r:?}");
    assert!((r.growth_rate_per_s + 0.5).abs() < 0.1, "{r:?}");
    assert!(r.growth_factor < 0.5 && r.fit_residual < 0.5, "{r:?}");
}

#[test]
fn growing_oscillation_diverges() {
    let c: Vec<f64> = (0..1000)
        .map(|n| 1.0 + 1e-3 * (0.8 * n as f64 * 0.01).exp() * (3.0 * n as f64 * 0.01).sin())
        .collect();
    let cl = vec![false; c.len()];
    let r = classify(input(&c, &cl, 1.25));
    assert_eq!(r.observed, Observed::Diverging, "{r:?}");
    assert!(r.growth_factor >= 2.0, "{r:?}");
}

#[test]
fn slow_decay_is_undecided_with_advice() {
    let c: Vec<f64> = (0..500)
        .map(|n| 1.0 + (-0.05 * n as f64 * 0.01).exp() * (3.0 * n as f64 * 0.01).cos())
        .collect();
    let cl = vec![false; c.len()];
    let r = classify(input(&c, &cl, 20.0));
    assert_eq!(r.observed, Observed::Undecided, "{r:?}");
    assert!(r.note.contains("run longer than 60.0 s"), "{}", r.note);
}

/// ρ = 1.001 per tick over 3000 ticks (×20 in all) is growth, not a floor.
#[test]
fn slow_growth_rho_1_001_over_3000_ticks_diverges() {
    let c: Vec<f64> = (0..3000)
        .map(|n| 1.0 + 1e-3 * 1.001f64.powi(n) * (0.05 * n as f64).sin())
        .collect();
    let cl = vec![false; c.len()];
    let r = classify(ms(input(&c, &cl, f64::INFINITY)));
    assert_eq!(r.observed, Observed::Diverging, "{r:?}");
}

/// A large decaying transient plus a small mode that grows ×403 over the run: the
/// full fit decays, the late fit grows; the growing mode decides.
#[test]
fn decaying_transient_plus_growing_mode_diverges() {
    let n_all = 3000;
    let c: Vec<f64> = (0..n_all)
        .map(|n| {
            let t = n as f64 * 0.01;
            1.0 + 10.0 * (-3.0 * t).exp() * (3.0 * t).cos()
                + 1e-6 * (403f64.ln() * n as f64 / n_all as f64).exp() * (3.0 * t).sin()
        })
        .collect();
    let cl = vec![false; c.len()];
    let r = classify(input(&c, &cl, 1.0));
    assert_eq!(r.observed, Observed::Diverging, "{r:?}");
}

/// A transient and then a mode growing only ×1.8 over the run: neither converging
/// (by the floor rule) nor diverging (by less than 2×) can be claimed.
#[test]
fn growth_of_1_8x_after_a_transient_is_not_converging() {
    let n_all = 5000usize;
    let c: Vec<f64> = (0..n_all)
        .map(|n| {
            let g = (1.8f64.ln() * n as f64 / n_all as f64).exp();
            1.0 - (-(n as f64) / 12.0).exp() + 1e-4 * g * (0.3 * n as f64).sin()
        })
        .collect();
    let cl = vec![false; c.len()];
    let r = classify(ms(input(&c, &cl, 0.012)));
    assert_ne!(r.observed, Observed::Converging, "{r:?}");
}

/// A fast transient followed by a stationary disturbance floor (held ticks in a
/// real-time run) converges; the same floor growing slowly does not.
#[test]
fn disturbance_floor_after_fast_transient() {
    let floor = |n: usize| 1e-4 * ((n * 7919 % 101) as f64 / 101.0 - 0.5);
    let c: Vec<f64> = (0..5000)
        .map(|n| 1.0 - (-(n as f64) / 12.0).exp() + floor(n))
        .collect();
    let cl = vec![false; c.len()];
    let r = classify(ms(input(&c, &cl, 0.012)));
    assert_eq!(r.observed, Observed::Converging, "{r:?}");
    assert!(r.note.contains("floor"), "{}", r.note);
    let g: Vec<f64> = (0..5000)
        .map(|n| 1.0 - (-(n as f64) / 12.0).exp() + floor(n) * (n as f64 / 1000.0).exp())
        .collect();
    let r = classify(ms(input(&g, &cl, 0.012)));
    assert_ne!(r.observed, Observed::Converging, "{r:?}");
}

/// Sporadic kicks (held ticks) each answered by a fast decay, shaped like a
/// real-time run: converging.
#[test]
fn sporadic_disturbances_on_a_fast_loop_converge() {
    let mut c = vec![0.0; 5000];
    let mut x = 0.0f64;
    let mut v = 0.0f64;
    for (n, slot) in c.iter_mut().enumerate() {
        // A kick every 97..163 ticks, a damped second-order response.
        let kick = if n == 0 {
            1.0
        } else if n % 131 == 0 {
            1e-3
        } else {
            0.0
        };
        let a = -0.02 * x - 0.2 * v + kick;
        v += a;
        x += v;
        *slot = 1.0 + x;
    }
    let cl = vec![false; c.len()];
    let r = classify(ms(input(&c, &cl, 0.01)));
    assert_eq!(r.observed, Observed::Converging, "{r:?}");
}

/// The input starts at tick 300: before it C is exactly constant (its change at the
/// floor). The floor before the input decides nothing; the growth after it does.
#[test]
fn late_input_unstable_is_diverging_not_the_floor_before_it() {
    let c: Vec<f64> = (0..1000)
        .map(|n| {
            if n < 300 {
                0.0
            } else {
                let k = n - 300;
                2.0 + 1.00325f64.powi(k) * (0.3 * k as f64).sin()
            }
        })
        .collect();
    let cl = vec![false; c.len()];
    let mut i = input(&c, &cl, f64::INFINITY);
    i.input_settled_tick = Some(300);
    let r = classify(i);
    assert_eq!(r.observed, Observed::Diverging, "{r:?}");
    assert_eq!(r.window_start_tick, 300);
    // Told the input started at 0, the same signal's floor would be in the window:
    // the window matters.
    i.input_settled_tick = Some(0);
    let r0 = classify(i);
    assert_eq!(r0.window_start_tick, 0);
}

#[test]
fn late_input_stable_converges() {
    let c: Vec<f64> = (0..2000)
        .map(|n| {
            if n < 500 {
                0.0
            } else {
                let t = (n - 500) as f64 * 0.01;
                1.0 - (-0.8 * t).exp() * (3.0 * t).cos()
            }
        })
        .collect();
    let cl = vec![false; c.len()];
    let mut i = input(&c, &cl, 1.25);
    i.input_settled_tick = Some(500);
    let r = classify(i);
    assert_eq!(r.observed, Observed::Converging, "{r:?}");
}

#[test]
fn too_short_after_the_input_or_never_input_free_is_undecided() {
    let c: Vec<f64> = (0..1000)
        .map(|n| (n as f64 * 0.1).sin() * 1.01f64.powi(n))
        .collect();
    let cl = vec![false; c.len()];
    let mut i = input(&c, &cl, 1.0);
    i.input_settled_tick = Some(980);
    let r = classify(i);
    assert_eq!(r.observed, Observed::Undecided, "{r:?}");
    assert!(r.note.contains("only 20 ticks"), "{}", r.note);
    i.input_settled_tick = None;
    let r = classify(i);
    assert_eq!(r.observed, Observed::Undecided, "{r:?}");
    // The same signal with a settled input diverges.
    i.input_settled_tick = Some(0);
    assert_eq!(classify(i).observed, Observed::Diverging);
}

#[test]
fn saturation_right_after_the_input_is_diverging() {
    let c: Vec<f64> = (0..1000)
        .map(|n| (n as f64 * 0.3).sin() * 1.2f64.powi(n.min(30)))
        .collect();
    let cl: Vec<bool> = (0..1000).map(|n| n >= 30).collect();
    let r = classify(input(&c, &cl, 1.0));
    assert_eq!(r.observed, Observed::Diverging, "{r:?}");
    assert!(r.note.contains("saturated at tick 30"), "{}", r.note);
}

#[test]
fn profile_settled_ticks() {
    use ForceProfile::*;
    let step = |a: f64, s: u64| Step {
        amplitude_n: a,
        start_tick: s,
    };
    assert_eq!(profile_settled_tick(&step(1.0, 300)), Some(300));
    assert_eq!(profile_settled_tick(&step(0.0, 300)), Some(0));
    let ramp = Ramp {
        slope_n_per_s: 1.0,
        start_tick: 3,
    };
    assert_eq!(profile_settled_tick(&ramp), None);
    assert_eq!(
        profile_settled_tick(&Samples(vec![0.0, 1.0, 1.0, 2.0, 2.0])),
        Some(3)
    );
    assert_eq!(profile_settled_tick(&Samples(vec![])), Some(0));
    assert_eq!(
        input_settled_tick(&[step(1.0, 300), step(-1.0, 400)]),
        Some(400)
    );
    assert_eq!(input_settled_tick(&[step(1.0, 300), ramp]), None);
}
