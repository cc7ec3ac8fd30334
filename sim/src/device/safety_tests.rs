//! The wrapper's limits, each with a case where it must act and one where it must not.

use super::*;
use crate::device::info::{Clocking, DeviceInfo};
use std::sync::{Arc, Mutex};

/// A device that records every force it was given and reports a scripted velocity.
#[derive(Debug, Clone)]
struct Probe {
    info: DeviceInfo,
    log: Arc<Mutex<Vec<[f64; 3]>>>,
    velocity: Arc<Mutex<[f64; 3]>>,
    fail: Arc<Mutex<bool>>,
}

impl Probe {
    fn new() -> Probe {
        Probe {
            info: DeviceInfo {
                model: "probe".into(),
                dof: 3,
                max_force_n: 8.5,
                max_stiffness_n_per_m: 1e3,
                max_damping_n_s_per_m: 10.0,
                workspace_m: [0.1; 3],
                nominal_rate_hz: 1000.0,
                clocking: Clocking::Paced,
            },
            log: Arc::default(),
            velocity: Arc::default(),
            fail: Arc::default(),
        }
    }
    fn forces(&self) -> Vec<[f64; 3]> {
        self.log.lock().unwrap().clone()
    }
}

impl HapticDevice for Probe {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }
    fn open(&mut self) -> Result<DeviceSample, DeviceError> {
        Ok(DeviceSample::default())
    }
    fn calibrate(&mut self) -> Result<(), DeviceError> {
        Ok(())
    }
    fn enable_forces(&mut self, _on: bool) -> Result<(), DeviceError> {
        Ok(())
    }
    fn exchange(&mut self, _tick: u64, force_n: [f64; 3]) -> Result<DeviceSample, DeviceError> {
        self.log.lock().unwrap().push(force_n);
        if *self.fail.lock().unwrap() {
            return Err(DeviceError::Driver("unplugged".into()));
        }
        Ok(DeviceSample {
            position_m: None,
            velocity_m_s: Some(*self.velocity.lock().unwrap()),
            buttons: 0,
        })
    }
    fn close(&mut self) -> Result<(), DeviceError> {
        Ok(())
    }
}

fn none() -> SafetyLimits {
    SafetyLimits {
        max_force_n: None,
        max_step_n: None,
        max_velocity_m_s: None,
        stale_hold_ticks: 5,
        fade_step_n: 0.1,
        enable_ramp_ticks: 0,
    }
}

fn opened(limits: SafetyLimits) -> (SafeDevice<Probe>, Probe) {
    let p = Probe::new();
    let mut d = SafeDevice::new(p.clone(), limits);
    d.open().unwrap();
    d.enable_forces(true).unwrap();
    (d, p)
}

#[test]
fn the_clamp_acts_above_the_limit_only() {
    let (mut d, _) = opened(SafetyLimits {
        max_force_n: Some(8.5),
        ..none()
    });
    let a = d.exchange(0, [20.0, -9.0, 8.5]);
    assert_eq!(a.force_n, [8.5, -8.5, 8.5]);
    assert!(a.clamped);
    // Within the limit: passed through bit for bit, no flag.
    let f = [8.499_999_999, -0.1, 1.0 / 3.0];
    let a = d.exchange(1, f);
    assert_eq!(a.force_n.map(f64::to_bits), f.map(f64::to_bits));
    assert!(!a.clamped);
}

#[test]
fn the_impulse_limit_bounds_the_change_per_tick_and_lets_small_changes_through() {
    let (mut d, _) = opened(SafetyLimits {
        max_step_n: Some(1.0),
        ..none()
    });
    let a = d.exchange(0, [3.0, 0.5, 0.0]);
    assert_eq!(a.force_n, [1.0, 0.5, 0.0]);
    assert!(a.step_limited);
    assert_eq!(d.exchange(1, [3.0, 0.5, 0.0]).force_n, [2.0, 0.5, 0.0]);
    let a = d.exchange(2, [2.9, 0.5, -0.9]);
    assert_eq!(a.force_n, [2.9, 0.5, -0.9], "changes of at most 1 N pass");
    assert!(!a.step_limited);
}

#[test]
fn the_velocity_limit_latches_zero_force_and_a_speed_at_the_limit_does_not() {
    let (mut d, p) = opened(SafetyLimits {
        max_velocity_m_s: Some(2.0),
        ..none()
    });
    *p.velocity.lock().unwrap() = [0.0, -2.0, 2.0];
    let a = d.exchange(0, [1.0; 3]);
    assert_eq!(a.fault, None, "at the limit is within it");
    assert_eq!(d.exchange(1, [1.0; 3]).force_n, [1.0; 3]);
    *p.velocity.lock().unwrap() = [0.0, 2.01, 0.0];
    let a = d.exchange(2, [1.0; 3]);
    assert_eq!(
        a.force_n, [1.0; 3],
        "the fast sample comes back from this tick"
    );
    assert!(matches!(a.fault, Some(DeviceFault::Velocity { .. })));
    // Latched: zero from the next tick on, even once the device is slow again.
    *p.velocity.lock().unwrap() = [0.0; 3];
    for n in 3..6 {
        assert_eq!(d.exchange(n, [1.0; 3]).force_n, [0.0; 3]);
    }
}

#[test]
fn a_failed_exchange_latches_zero_force() {
    let (mut d, p) = opened(none());
    assert_eq!(d.exchange(0, [1.0; 3]).fault, None);
    *p.fail.lock().unwrap() = true;
    assert_eq!(d.exchange(1, [1.0; 3]).fault, Some(DeviceFault::Exchange));
    assert!(matches!(d.last_error(), Some(DeviceError::Driver(_))));
    *p.fail.lock().unwrap() = false;
    assert_eq!(d.exchange(2, [1.0; 3]).force_n, [0.0; 3]);
}

#[test]
fn a_stale_command_is_held_then_faded_and_a_fresh_one_returns_bumplessly() {
    let (mut d, _) = opened(none());
    d.exchange(0, [0.5, -0.25, 0.0]);
    // Stale for the hold (5 ticks): the force does not move.
    for n in 1..=5 {
        let a = d.exchange_held(n);
        assert!(a.stale);
        assert_eq!(a.force_n, [0.5, -0.25, 0.0], "tick {n} within the hold");
    }
    // Then it fades at 0.1 N per tick.
    let a = d.exchange_held(6);
    assert!((a.force_n[0] - 0.4).abs() < 1e-12 && (a.force_n[1] + 0.15).abs() < 1e-12);
    for n in 7..=11 {
        d.exchange_held(n);
    }
    assert_eq!(d.last_force_n(), [0.0; 3], "faded to zero");
    // A fresh command comes back at the fade step, not as a jump.
    let a = d.exchange(12, [0.3, 0.0, 0.0]);
    assert!(!a.stale);
    assert!((a.force_n[0] - 0.1).abs() < 1e-12);
    d.exchange(13, [0.3, 0.0, 0.0]);
    d.exchange(14, [0.3, 0.0, 0.0]);
    assert_eq!(d.exchange(15, [0.3, 0.0, 0.0]).force_n, [0.3, 0.0, 0.0]);
}

#[test]
fn skipped_tick_numbers_count_as_stale_and_consecutive_ones_do_not() {
    let (mut d, _) = opened(none());
    for n in 0..100 {
        assert_eq!(d.exchange(n, [2.0, 0.0, 0.0]).force_n, [2.0, 0.0, 0.0]);
    }
    // 20 ticks never exchanged (beyond the 5-tick hold): the next command is
    // approached from the held force, at the fade step, rather than stepped to.
    let a = d.exchange(120, [-2.0, 0.0, 0.0]);
    assert!((a.force_n[0] - 1.9).abs() < 1e-12, "{:?}", a.force_n);
}

#[test]
fn the_ramp_on_enable_scales_the_first_ticks_and_none_passes_through() {
    let (mut d, _) = opened(SafetyLimits {
        enable_ramp_ticks: 4,
        ..none()
    });
    let f: Vec<f64> = (0..6).map(|n| d.exchange(n, [2.0; 3]).force_n[0]).collect();
    assert_eq!(f, [0.5, 1.0, 1.5, 2.0, 2.0, 2.0]);
    let (mut d, _) = opened(none());
    assert_eq!(d.exchange(0, [2.0; 3]).force_n, [2.0; 3]);
    // Disabled forces are zero whatever the command.
    d.enable_forces(false).unwrap();
    assert_eq!(d.exchange(1, [2.0; 3]).force_n, [0.0; 3]);
}

#[test]
fn dropping_the_wrapper_commands_zero_force_and_keeping_it_does_not() {
    let (mut d, p) = opened(SafetyLimits {
        max_force_n: Some(8.5),
        ..none()
    });
    d.exchange(0, [3.0, 0.0, -1.0]);
    assert_eq!(
        p.forces().last(),
        Some(&[3.0, 0.0, -1.0]),
        "alive: the force stays"
    );
    drop(d);
    assert_eq!(
        p.forces().last(),
        Some(&[0.0; 3]),
        "dropped: zero force last"
    );
    // A device never opened is not driven on drop.
    let p = Probe::new();
    drop(SafeDevice::new(p.clone(), none()));
    assert!(p.forces().is_empty());
}

#[test]
fn the_loop_defaults_pass_every_command_through_bit_for_bit() {
    let (mut d, _) = opened(SafetyLimits::for_loop(1e-3, Some(8.5)));
    let mut x = 0.123_456_789_f64;
    for n in 0..10_000 {
        x = (x.abs() * 3.999 + 0.1).fract() * 8.0 - 4.0;
        let f = [x, -x / 3.0, x * 1e-9];
        assert_eq!(
            d.exchange(n, f).force_n.map(f64::to_bits),
            f.map(f64::to_bits)
        );
    }
}
