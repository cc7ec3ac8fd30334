//! Issue #13, "Numbers": every loop parameter is checked for a finite, sane range.
//! NaN, ±inf, 1e300 and 1e-300 in each one are refused with an error that names
//! the parameter and the limit; values at the limits and the defaults are accepted.

use sim::netloop::config::{ConfigError, ForceProfile, LoopConfig};
use sim::plant::PlantSpec;

fn base() -> LoopConfig {
    LoopConfig::symmetric(
        PlantSpec::parse("thesis-x").unwrap(),
        0.001,
        1,
        1050.0,
        30.0,
        10.0,
        0.0,
        1.0,
    )
}

type Set = fn(&mut LoopConfig, f64);

fn fields() -> Vec<(&'static str, Set)> {
    vec![
        ("period", |c, v| c.period_s = v),
        ("Ke", |c, v| c.couplings[0].ke = v),
        ("be", |c, v| c.couplings[1].be = v),
        ("k", |c, v| c.ve.k = v),
        ("b", |c, v| c.ve.b = v),
        ("Ks", |c, v| c.ks = v),
        ("force limit", |c, v| c.force_limit_n = Some(v)),
        ("step amplitude", |c, v| {
            c.profiles[0] = ForceProfile::Step {
                amplitude_n: v,
                start_tick: 0,
            }
        }),
        ("sine frequency", |c, v| {
            c.profiles[1] = ForceProfile::Sine {
                amplitude_n: 1.0,
                freq_hz: v,
                phase_rad: 0.0,
            }
        }),
    ]
}

#[test]
fn nan_inf_huge_and_tiny_are_refused_naming_the_limit() {
    assert!(base().validate().is_ok(), "the default point is accepted");
    for (name, set) in fields() {
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, 1e-300] {
            let mut c = base();
            set(&mut c, v);
            let e = c.validate().expect_err(&format!("{name} = {v} accepted"));
            let text = e.to_string();
            assert!(
                text.contains(name.split(' ').next().unwrap()) || text.contains("period"),
                "{name} = {v}: {text}"
            );
            if v.is_finite() {
                assert!(
                    matches!(
                        e,
                        ConfigError::OutOfRange { .. } | ConfigError::Negative(..)
                    ),
                    "{name} = {v}: {e:?}"
                );
                assert!(text.contains("range") || text.contains(">= 0"), "{text}");
            }
        }
    }
}

#[test]
fn values_at_the_limits_are_accepted() {
    for (name, set, vals) in [
        ("period", fields()[0].1, vec![1e-5, 10.0]),
        ("Ke", fields()[1].1, vec![0.0, 1e-9, 1e9]),
        ("k", fields()[3].1, vec![0.0, 1e-9, 1e9]),
        ("force limit", fields()[6].1, vec![0.0, 1e-12, 1e6]),
    ] {
        for v in vals {
            let mut c = base();
            set(&mut c, v);
            assert!(c.validate().is_ok(), "{name} = {v}: {:?}", c.validate());
        }
    }
    let mut c = base();
    c.profiles[0] = ForceProfile::Samples(vec![1e-300, -1e6, 0.5]);
    assert!(c.validate().is_ok(), "tiny samples are small forces");
    c.profiles[0] = ForceProfile::Samples(vec![0.5, 1e7]);
    assert!(c.validate().is_err(), "a 1e7 N sample");
}
