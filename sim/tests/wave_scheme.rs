//! The wave scheme (issue #12): the Jury prediction of the probed wave loop agrees
//! with the observed class of the offline run over d = 1..50, beside the raw loop at
//! the same coupling, and a wave impedance too stiff for the device is predicted
//! unstable and diverges (the negative answer).

mod common;
use sim::check::agreement::axis_agrees;
use sim::check::classify::{classify, input_settled_tick, Classification, ClassifyInput, Observed};
use sim::netloop::scheme::Scheme;
use sim::netloop::{simulate, LoopConfig};
use sim::plant::Axis;
use sim::predict::predict;
use sim::stability::Verdict;

/// `run`'s design for d = 1 (T = 1 ms, k = 10 N/m, Ke = 1300 N/m, be = 33 N·s/m) at
/// delay `d`, with `scheme`.
fn cfg(d: usize, scheme: Scheme) -> LoopConfig {
    common::run_design(d, scheme)
}

/// The observed class of an offline run of `ticks`, classified as `check` does, with
/// the prediction it is judged against.
fn observe(c: &LoopConfig, ticks: u64) -> (sim::predict::Prediction, Classification) {
    let p = predict(c, Axis::X).unwrap();
    let tr = simulate(c, ticks).unwrap();
    let c1: Vec<f64> = tr.user1.iter().map(|r| r.c[0]).collect();
    let clamped: Vec<bool> = tr
        .user1
        .iter()
        .map(|r| r.flags & sim::netloop::record::FLAG_CLAMPED != 0)
        .collect();
    let o = classify(ClassifyInput {
        c1: &c1,
        clamped: &clamped,
        period_s: c.period_s,
        steady_state_n: p.c1_steady_state,
        dominant_freq_rad_s: p.dominant_pole.freq_rad_s,
        predicted_time_constant_s: p.dominant_pole.time_constant_s,
        input_settled_tick: input_settled_tick(&c.profiles),
    });
    (p, o)
}

/// Predicted verdict, observed class, and whether they agree, for a 20 s offline run.
fn judge(c: &LoopConfig) -> (Verdict, Observed, Option<bool>, f64) {
    let (p, o) = observe(c, 20_000);
    (
        p.verdict,
        o.observed,
        axis_agrees(p.verdict, o.observed),
        p.max_root_modulus,
    )
}

#[test]
fn wave_prediction_agrees_with_the_observed_class_over_d_1_to_50() {
    let wave = Scheme::Wave { b_ns_per_m: 33.0 };
    let mut raw_unstable = Vec::new();
    for d in 1..=50 {
        let (pv, ob, agree, rho) = judge(&cfg(d, wave));
        assert_eq!(
            agree,
            Some(true),
            "wave d={d}: predicted {pv:?} (ρ = {rho}), observed {ob:?}"
        );
        assert_eq!(pv, Verdict::Stable, "wave d={d}: ρ = {rho}");
        let (rv, rob, ragree, rrho) = judge(&cfg(d, Scheme::Raw));
        assert_eq!(
            ragree,
            Some(true),
            "raw d={d}: predicted {rv:?} (ρ = {rrho}), observed {rob:?}"
        );
        if rv == Verdict::Unstable {
            raw_unstable.push(d);
        }
    }
    // The raw loop's delay margin at this design is 22 ticks: unstable from 23 on,
    // where the wave loop converges.
    assert_eq!(raw_unstable, (23..=50).collect::<Vec<_>>());
}

#[test]
fn a_wave_impedance_too_stiff_for_the_device_is_predicted_unstable_and_diverges() {
    // b = 330 N·s/m acts as a 330 N·s/m damper on the sender's device at T = 1 ms,
    // beyond what the discrete loop can hold, at any delay.
    for d in [1, 5, 20, 50] {
        // With the PHANToM's force clamp, as a networked run has it: the divergence
        // saturates instead of overflowing.
        let mut c = cfg(d, Scheme::Wave { b_ns_per_m: 330.0 });
        c.force_limit_n = Some(sim::netloop::PHANTOM_MAX_FORCE_N);
        let (pv, ob, agree, rho) = judge(&c);
        assert_eq!(pv, Verdict::Unstable, "d={d}: ρ = {rho}");
        assert_eq!(ob, Observed::Diverging, "d={d}");
        assert_eq!(agree, Some(true));
    }
}

#[test]
fn the_probed_polynomial_has_the_state_matrix_eigenvalues() {
    // The prediction's roots are the probed matrix's eigenvalues minus the two
    // structural ones at z = 1.
    let c = cfg(7, Scheme::Wave { b_ns_per_m: 33.0 });
    let p = predict(&c, Axis::X).unwrap();
    let eig = sim::netloop::state_matrix::state_eigenvalues(&c, 0)
        .unwrap()
        .unwrap();
    assert_eq!(p.roots.len() + 2, eig.len());
    let rho_eig = eig
        .iter()
        .filter(|z| (**z - nalgebra::Complex::new(1.0, 0.0)).norm() > 1e-6)
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    assert!(
        (p.max_root_modulus - rho_eig).abs() < 1e-7,
        "{} vs {rho_eig}",
        p.max_root_modulus
    );
}

#[test]
fn the_wave_scheme_refuses_what_it_cannot_model() {
    let mut c = cfg(1, Scheme::Wave { b_ns_per_m: 33.0 });
    c.delays = [0, 1];
    assert!(
        c.validate().is_err(),
        "zero delay: algebraic loop across the channel"
    );
    for b in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let c = cfg(1, Scheme::Wave { b_ns_per_m: b });
        assert!(c.validate().is_err(), "b = {b}");
    }
    let c = cfg(3, Scheme::Wave { b_ns_per_m: 33.0 });
    assert!(c.validate().is_ok());
}

#[test]
fn the_schedule_replay_reproduces_a_wave_run_bit_for_bit() {
    use sim::netloop::replay::{replay, Schedule};
    for d in [1, 30] {
        let mut c = cfg(d, Scheme::Wave { b_ns_per_m: 33.0 });
        c.force_limit_n = Some(sim::netloop::PHANTOM_MAX_FORCE_N);
        let tr = simulate(&c, 4000).unwrap();
        let sched = Schedule::from_rows(&tr.user1, &tr.user2, &tr.server);
        let rp = replay(&c, &sched).unwrap();
        assert_eq!(rp, tr, "d={d}");
        let rep = sim::check::check_replay(&c, &tr.user1, &tr.user2, &tr.server, 0.0).unwrap();
        assert!(rep.holds && rep.values_differing == 0, "d={d}");
        // The same recording replayed as a raw loop does not hold: the replay runs
        // the scheme, it does not echo the rows.
        let mut raw = c.clone();
        raw.scheme = Scheme::Raw;
        let rep = sim::check::check_replay(&raw, &tr.user1, &tr.user2, &tr.server, 0.0).unwrap();
        assert!(!rep.holds, "d={d}");
    }
}

/// The whole judgement `check` makes, rates included, on an offline run of `ticks`
/// (its schedule is the nominal one): the verdict pair, the exact realized rate and
/// the observed rate, held against it only when the fit spans half a period of the
/// realized mode (`guard`; off: always held). Returns the agreement, whether the rate
/// was held, and the evidence.
fn judge_with_rates(c: &LoopConfig, ticks: u64, guard: bool) -> (Option<bool>, bool, String) {
    use sim::check::agreement::axis_agrees_with_rates;
    use sim::check::{fit_short_of_half_period, min_rate_span_s, rate_check, realized_rate};
    use sim::netloop::replay::Schedule;
    let (p, o) = observe(c, ticks);
    let r = realized_rate(c, &Schedule::nominal(c, ticks), 0).unwrap();
    let need = min_rate_span_s(r.freq_rad_s);
    let short = guard && fit_short_of_half_period(&r, &o).is_some();
    let rate = (o.growth_rate_per_s.is_finite() && !short)
        .then(|| (o.growth_rate_per_s * c.period_s).exp());
    let agree = axis_agrees_with_rates(p.verdict, Some(r.rho_per_tick), o.observed, rate);
    let why = format!(
        "predicted {:?}, observed {:?} ({}), realized {} (half period {need:.3} s), {:?}",
        p.verdict,
        o.observed,
        o.note,
        r.rho_per_tick,
        rate_check(Some(r.rho_per_tick), rate)
    );
    (agree, rate.is_some(), why)
}

/// `check`'s rate test on the wave loop at several delays and run lengths. A 5 s
/// lockstep run at d = 1 (`run --scheme wave --mode lockstep --duration 5`) converges
/// as predicted, but its fit spans 0.4 s of a mode whose half period is 0.565 s, and
/// read the phase as a slower rate (ratio 0.827): without the half-period rule it
/// disagrees, which this test shows too; with it, the rate of that fit is not held.
/// Where the fit is long enough the rate is still held (and matches or decays
/// faster), so the rule is not a constant.
#[test]
fn the_rate_check_agrees_on_wave_runs_of_several_lengths() {
    let wave = Scheme::Wave { b_ns_per_m: 33.0 };
    let mut held = 0;
    for d in [1, 2, 5, 10, 20, 30, 50] {
        for ticks in [2000, 3000, 5000, 10_000] {
            let (agree, h, why) = judge_with_rates(&cfg(d, wave), ticks, true);
            assert_eq!(agree, Some(true), "wave d={d} ticks={ticks}: {why}");
            held += usize::from(h);
        }
    }
    assert!(held >= 14, "the rate was held on only {held} of 28 runs");
    let (agree, h, why) = judge_with_rates(&cfg(1, wave), 5000, true);
    assert!(agree == Some(true) && !h, "d=1, 5 s: {why}");
    let (agree, h, why) = judge_with_rates(&cfg(1, wave), 5000, false);
    assert!(
        agree == Some(false) && h,
        "d=1, 5 s without the rule: {why}"
    );
    // The raw loop on both sides of its margin (unstable from d = 23): the rate test
    // still agrees with a diverging run.
    for d in [1, 22, 23, 30] {
        let (agree, _, why) = judge_with_rates(&cfg(d, Scheme::Raw), 5000, true);
        assert_eq!(agree, Some(true), "raw d={d}: {why}");
    }
}

/// The largest change per tick of user 1's motor command `R − F` (the VE force plus
/// the wave channel's sender-end force, without the hand's own force), N, over
/// `ticks` of an offline run with the profiles `p1`, `p2`.
fn largest_command_step_n(
    c: &LoopConfig,
    profiles: [sim::netloop::config::ForceProfile; 2],
    ticks: u64,
) -> f64 {
    let mut c = c.clone();
    c.profiles = profiles;
    let tr = simulate(&c, ticks).unwrap();
    let cmd: Vec<f64> = tr.user1.iter().map(|r| r.r[0] - r.f[0]).collect();
    cmd.windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max)
}

/// Wave's force steps at the hand on unfaulted ticks are its answer to the profile's
/// 1 N step of human force within one tick: the sender-end damper `b·X_j` follows the
/// device's velocity at once (0.73 N on tick 2 offline, as in real time). A hand does
/// not step its force in 1 ms: with the same 1 N reached in 50 ms (a 20 N/s ramp) or a
/// 2 Hz sine the largest step is 0.027 N and 0.017 N, raw's size (0.027 N, 0.016 N).
#[test]
fn wave_steps_at_the_hand_come_from_a_step_of_human_force() {
    let wave = cfg(1, Scheme::Wave { b_ns_per_m: 33.0 });
    let raw = cfg(1, Scheme::Raw);
    use sim::netloop::config::ForceProfile;
    let step = |a: f64| ForceProfile::Step {
        amplitude_n: a,
        start_tick: 0,
    };
    let ramp = |s: f64| ForceProfile::Ramp {
        slope_n_per_s: s,
        start_tick: 0,
    };
    let sine = |a: f64| ForceProfile::Sine {
        amplitude_n: a,
        freq_hz: 2.0,
        phase_rad: 0.0,
    };
    let s = largest_command_step_n(&wave, [step(1.0), step(-1.0)], 3000);
    assert!(s > 0.5, "wave, step input: {s} N");
    for (name, p) in [
        ("ramp 20 N/s", [ramp(20.0), ramp(-20.0)]),
        ("sine 1 N 2 Hz", [sine(1.0), sine(-1.0)]),
    ] {
        let w = largest_command_step_n(&wave, p.clone(), 3000);
        let r = largest_command_step_n(&raw, p, 3000);
        assert!(w < 0.05 && w < 2.0 * r, "{name}: wave {w} N, raw {r} N");
    }
}

/// The wave integrals and the drift correction stay out of the probed state
/// (`LoopState::state_vector`): at a constant delay no sample is missed and the
/// correction is exactly zero, so the prediction is the one made before they existed
/// (ρ printed by that build's `predict --ke 1300 --be 33 --scheme wave --delay 1`
/// and `--delay 30`: 0.99899475 and 0.99893588), not a marginal one from the
/// integrators' eigenvalues at z = 1.
#[test]
fn the_drift_correction_leaves_the_wave_prediction_unchanged() {
    for (d, rho) in [(1, 0.99899475), (30, 0.99893588)] {
        let c = cfg(d, Scheme::Wave { b_ns_per_m: 33.0 });
        let p = predict(&c, Axis::X).unwrap();
        assert_eq!(p.verdict, Verdict::Stable, "d = {d}");
        assert!(
            (p.max_root_modulus - rho).abs() < 5e-9,
            "d = {d}: {} against {rho}",
            p.max_root_modulus
        );
    }
}
