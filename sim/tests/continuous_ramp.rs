//! The continuous ramp of (4-58): the human force R fed to the plant by a first-order
//! hold ([`ForceHold::Linear`]) against the default per-tick hold.

use sim::lti::Poly;
use sim::netloop::charpoly::{char_poly_symmetric_raw, discrete_plant};
use sim::netloop::config::ConfigError;
use sim::netloop::thesis_printed::{eq_4_58_dc, eq_4_58_num, eq_4_58_num_corrected};
use sim::netloop::{ForceHold, ForceProfile, LoopConfig};
use sim::plant::{Axis, PlantSpec};
use sim::transient::loop_response::{c1_step_response, ramp_tail};

fn thesis(k: f64, ke: f64, be: f64, hold: ForceHold) -> LoopConfig {
    let mut c = LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), 0.01, 1, ke, be, k, 0.0, 1.0);
    c.force_hold = hold;
    c
}

fn ramps(mut c: LoopConfig, start1: u64) -> LoopConfig {
    c.profiles = [
        ForceProfile::Ramp {
            slope_n_per_s: 1.0,
            start_tick: start1,
        },
        ForceProfile::Ramp {
            slope_n_per_s: -1.0,
            start_tick: 0,
        },
    ];
    c
}

/// The numerator of the simulated `C_1(z)` over the known denominator
/// `D = (4-51)·(z − 1)²` (scaled to the printed leading 2): `N = D·C_1` from the first
/// samples, and the largest later term of `D·C_1`, which is 0 when `C_1 = N/D`.
fn numerator_over_d(c: &LoopConfig) -> (Vec<f64>, f64) {
    let tr = sim::netloop::simulate(c, 80).unwrap();
    let cs: Vec<f64> = tr.server.iter().map(|r| r.c1[0]).collect();
    let d = char_poly_symmetric_raw(c, Axis::X)
        .unwrap()
        .mul(&Poly::new(vec![1.0, -2.0, 1.0]))
        .descending();
    let s = 2.0 / d[0];
    let m = d.len() - 1;
    let conv = |j: usize| -> f64 { (0..=j.min(m)).map(|k| s * d[k] * cs[j - k]).sum() };
    let n: Vec<f64> = (0..=m).map(conv).collect();
    let residual = (m + 1..70).map(|j| conv(j).abs()).fold(0.0, f64::max);
    (n, residual)
}

fn rel_diff(ours: &[f64], printed: &[f64]) -> Vec<f64> {
    let scale = printed.iter().map(|c| c.abs()).fold(0.0, f64::max);
    ours.iter()
        .zip(printed)
        .map(|(o, p)| (o - p).abs() / scale)
        .collect()
}

/// (4-58) is the loop's response to the *continuous* ramps: the simulated `C_1` under
/// [`ForceHold::Linear`] is `N/((4-51)·(z − 1)²)` exactly (later terms of `D·C_1`
/// vanish to 1e-15 of N), and N equals the printed `N_1` to 1e-5 of its largest
/// coefficient once two exponent typos are corrected (the z⁵ factor 1.015978e-3,
/// printed e-2; z⁴'s be term 0.14082159, printed 1.4082159). The per-tick hold gives
/// another numerator (its z⁵ coefficient is 0): the printed one is not the staircase's.
#[test]
fn reproduces_4_58_as_the_continuous_ramp_response() {
    for &(ke, be) in &[(1.0, 17.0), (322.0, 0.0), (50.0, 5.0)] {
        let (n, residual) = numerator_over_d(&ramps(thesis(1.0, ke, be, ForceHold::Linear), 0));
        let scale = n.iter().map(|c| c.abs()).fold(0.0, f64::max);
        assert!(residual < 1e-9 * scale, "Ke={ke} be={be}: {residual}");
        assert!(n[0].abs() < 1e-12 * scale && n[6].abs() < 1e-12 * scale);
        let ours = &n[1..6];
        let fixed = &eq_4_58_num_corrected(ke, be)[..5];
        let d = rel_diff(ours, fixed);
        for (i, (o, (p, r))) in ours.iter().zip(fixed.iter().zip(&d)).enumerate() {
            println!(
                "(4-58) N1 Ke={ke} be={be} z^{}: printed (corrected) {p:+.8e} ours {o:+.8e} rel {r:.1e}",
                5 - i
            );
        }
        assert!(d.iter().all(|&r| r < 1e-5), "Ke={ke} be={be}: {d:?}");
        // The typos show against the digits as printed (be = 0 hides the second).
        let as_printed = rel_diff(ours, &eq_4_58_num(ke, be)[..5]);
        assert!(as_printed[0] > 0.5, "{as_printed:?}");
        if be > 0.0 {
            assert!(as_printed[1] > 0.1, "{as_printed:?}");
        }
        // The held (staircase) ramp is a different response.
        let (held, _) = numerator_over_d(&ramps(thesis(1.0, ke, be, ForceHold::PerTick), 0));
        assert!(held[1].abs() < 1e-12 * scale, "held z^5 {}", held[1]);
        let worst = rel_diff(&held[1..6], fixed).into_iter().fold(0.0, f64::max);
        assert!(worst > 0.1, "held vs printed {worst}");
    }
}

/// The negative case: the two readings do not give the same e_ss. Held per tick,
/// `R_1 − C_1` converges to `1/(4 k Ke Ks g)` (g = T·n(1)/d(1), the summed sampled
/// velocity per N of held force) and C_1's slope is R_1's. Under the continuous ramp
/// the force on the device is a sawtooth within each tick; its sampled velocity does
/// not average to zero, the couplings integrate it, and C_1 rises at
/// `DC(∞) = G_p(0)/g` times R_1's slope (G_p(0) = 22.53/304 m/N, the continuous
/// static compliance): the error drifts and (4-62)'s e_ss is infinite. The printed
/// (4-58) (typos corrected) has the same DC(∞) to its rounding.
#[test]
fn the_continuous_ramp_has_no_finite_e_ss_and_the_held_one_has() {
    let p = discrete_plant(&PlantSpec::Thesis(Axis::X), Axis::X, 0.01).unwrap();
    let g = 0.01 * p.num.eval(1.0) / p.den.eval(1.0);
    let gp0 = 22.53 / 304.0;
    for &(k, ke, be) in &[(1.0, 1.0, 17.0), (10.0, 1.0, 17.0), (0.01, 176.0, 19.9)] {
        let ticks = 200_000;
        let held = ramp_tail(&ramps(thesis(k, ke, be, ForceHold::PerTick), 0), 1.0, ticks).unwrap();
        let cont = ramp_tail(&ramps(thesis(k, ke, be, ForceHold::Linear), 0), 1.0, ticks).unwrap();
        let e_held = held.error_n.expect("the held ramp's error converges");
        let expect = 1.0 / (4.0 * k * ke * g);
        assert!(
            (e_held - expect).abs() < 1e-6 * expect,
            "k={k}: {e_held} vs {expect}"
        );
        assert!((held.dc_slope_ratio.unwrap() - 1.0).abs() < 1e-9);
        assert_eq!(
            cont.error_n, None,
            "k={k}: the continuous ramp's error must drift"
        );
        let dc = cont.dc_slope_ratio.expect("C1's slope settles");
        println!(
            "k={k} Ke={ke} be={be}: e_ss held per tick {e_held:.6} N; continuous ramp: none, DC(∞) = {dc:.9} (G_p(0)/g = {:.9})",
            gp0 / g
        );
        assert!((dc - gp0 / g).abs() < 1e-8, "k={k}: {dc} vs {}", gp0 / g);
    }
    let printed = eq_4_58_dc(1.0, 17.0);
    println!("DC(∞) of the printed (4-58), typos corrected: {printed:.6}");
    assert!((printed - gp0 / g).abs() < 1e-3, "{printed}");
}

/// (4-54) under both readings: a step switches at its tick, so the continuous
/// reading of a step is the held one; the step responses agree to rounding (the
/// first-order-hold plant's Φ, Γ0 come from a larger matrix exponential).
#[test]
fn steps_are_the_same_under_both_holds() {
    for start in [0, 7] {
        let mut a = thesis(1.0, 1.0, 17.0, ForceHold::PerTick);
        for (p, amp) in a.profiles.iter_mut().zip([1.0, -1.0]) {
            *p = ForceProfile::Step {
                amplitude_n: amp,
                start_tick: start,
            };
        }
        let b = LoopConfig {
            force_hold: ForceHold::Linear,
            ..a.clone()
        };
        let ra = c1_step_response(&a, 3000).unwrap();
        let rb = c1_step_response(&b, 3000).unwrap();
        let d = ra
            .values()
            .iter()
            .zip(rb.values())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-12, "start {start}: {d}");
    }
}

fn fnv(h: &mut u64, x: f64) {
    for b in x.to_bits().to_le_bytes() {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x100000001b3);
    }
}

/// FNV-1a over every recorded value of 5000 ticks (X, C, Y, O, F, R, passivity energy
/// of both users; the server's V and C1).
fn trajectory_hash(c: &LoopConfig) -> u64 {
    let tr = sim::netloop::simulate(c, 5000).unwrap();
    let mut h = 0xcbf29ce484222325u64;
    for (u1, (u2, s)) in tr.user1.iter().zip(tr.user2.iter().zip(&tr.server)) {
        for u in [u1, u2] {
            for a in 0..3 {
                for v in [u.x[a], u.c[a], u.y[a], u.o[a], u.f[a], u.r[a]] {
                    fnv(&mut h, v);
                }
            }
            fnv(&mut h, u.po_energy_j);
        }
        fnv(&mut h, s.v[0]);
        fnv(&mut h, s.c1[0]);
    }
    h
}

/// The default hold is the loop as it was, bit for bit: these hashes were computed
/// by the same function on the commit before the hold existed (5a1e6e5), for the
/// thesis step and for ramps (one starting late). A serialized default config has no
/// `force_hold` key, and a config without one reads as [`ForceHold::PerTick`]; the
/// linear hold changes the ramp's trajectory (so the hash can fail).
#[test]
fn the_default_hold_is_the_previous_loop_bit_for_bit() {
    let step = thesis(1.0, 1.0, 17.0, ForceHold::default());
    let ramp = ramps(step.clone(), 3);
    assert_eq!(trajectory_hash(&step), 0xea13e566d736ed29);
    assert_eq!(trajectory_hash(&ramp), 0xdae14076ba342994);
    let linear = LoopConfig {
        force_hold: ForceHold::Linear,
        ..ramp.clone()
    };
    assert_ne!(trajectory_hash(&linear), 0xdae14076ba342994);
    let json = serde_json::to_string(&step).unwrap();
    assert!(!json.contains("force_hold"), "{json}");
    let back: LoopConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back.force_hold, ForceHold::PerTick);
    let json = serde_json::to_string(&linear).unwrap();
    assert!(json.contains("\"force_hold\":\"Linear\""), "{json}");
}

/// The nonlinear PHANToM and a force clamp cannot take the continuous ramp: refused
/// with the reason, not run with a silently held R.
#[test]
fn the_linear_hold_is_refused_where_it_is_not_modelled() {
    let mut c = thesis(1.0, 1.0, 17.0, ForceHold::Linear);
    assert!(c.validate().is_ok());
    c.plants = [PlantSpec::Nonlinear, PlantSpec::Nonlinear];
    assert!(matches!(c.validate(), Err(ConfigError::LinearHold(_))));
    let mut c = thesis(1.0, 1.0, 17.0, ForceHold::Linear);
    c.force_limit_n = Some(8.5);
    let e = c.validate().unwrap_err();
    assert!(matches!(e, ConfigError::LinearHold(_)));
    assert!(e.to_string().contains("clamp"), "{e}");
    c.force_hold = ForceHold::PerTick;
    assert!(c.validate().is_ok());
}
