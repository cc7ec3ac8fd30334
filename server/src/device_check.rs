//! The capability check of a Join, sans-IO: a session coupling stiffer than the
//! joining device renders stably is refused (Reject DeviceLimit), unless the server
//! hosts with `--allow-unstable`.
//!
//! The device states its largest stable wall stiffness at its nominal rate (HDAPI's
//! `HD_NOMINAL_MAX_STIFFNESS`; `sim::device::stable_limits` for a simulated one), and
//! the session's coupling spring `Ke` is compared with it as stated, whatever the
//! session's own rate: an HDAPI application clamps its stiffness to that nominal
//! figure the same way. Damping is announced but not refused on: the one-port
//! wall's damping bound is far below what the two-user loop is stable with (the
//! thesis's be = 17 N·s/m at 100 Hz against the PHANToM model's 14.8 N·s/m wall
//! limit there), so the loop's own prediction (`predict`, the server's stability
//! guard) is the judge of the coupling's damping, not this check.
//!
//! The wave scheme's impedance b is different: the channel's sender-end force
//! `b·X_j − √(2b)·v_j` is, at low frequency, a damper acting on the device alone
//! (`docs/schemes.md`, "Choosing b"), so a b above the device's largest stable
//! one-port damping is refused like a Ke above its stiffness. For the thesis x plant
//! at 1 kHz that limit is about 89 N·s/m (`1 + a > b·g` for the ZOH-sampled
//! `22.53/(s + 303)`); the wave loop itself is unstable from b ≈ 50, which the
//! stability guard refuses first.

use protocol::{DeviceCaps, SlotRequest};
use sim::netloop::LoopConfig;

/// Why a Join's device cannot take the session's coupling, or None when it can (or
/// `allow_unstable` is set). The coupling checked is the requested slot's, or the
/// stiffer of the two when any slot will do.
pub fn device_refusal(
    cfg: &LoopConfig,
    slot: SlotRequest,
    caps: &DeviceCaps,
    allow_unstable: bool,
) -> Option<String> {
    if allow_unstable {
        return None;
    }
    let ke = match slot {
        SlotRequest::One => cfg.couplings[0].ke,
        SlotRequest::Two => cfg.couplings[1].ke,
        SlotRequest::Any => cfg.couplings[0].ke.max(cfg.couplings[1].ke),
    };
    if ke > caps.max_stiffness_n_per_m {
        return Some(format!(
            "the session's coupling Ke = {ke} N/m is stiffer than the device's stable maximum {:.1} N/m at its {} Hz (start the server with --allow-unstable to host it anyway)",
            caps.max_stiffness_n_per_m, caps.nominal_rate_hz
        ));
    }
    match cfg.scheme {
        sim::netloop::scheme::Scheme::Wave { b_ns_per_m } if b_ns_per_m > caps.max_damping_n_s_per_m => {
            Some(format!(
                "the session's wave impedance b = {b_ns_per_m} N·s/m, a damper on the device, is above the device's stable maximum damping {:.1} N·s/m at its {} Hz (start the server with --allow-unstable to host it anyway)",
                caps.max_damping_n_s_per_m, caps.nominal_rate_hz
            ))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn caps(k: f64) -> DeviceCaps {
        DeviceCaps {
            max_force_n: 8.5,
            max_stiffness_n_per_m: k,
            max_damping_n_s_per_m: 10.0,
            nominal_rate_hz: 1000.0,
        }
    }

    /// `run`'s designed loop: T = 1 ms, Ke = 1300 N/m, be = 33 N·s/m, k = 10 N/m.
    fn run_design() -> LoopConfig {
        LoopConfig::symmetric(
            sim::plant::PlantSpec::parse("thesis-x").unwrap(),
            1e-3,
            1,
            1300.0,
            33.0,
            10.0,
            0.0,
            1.0,
        )
    }

    #[test]
    fn a_coupling_stiffer_than_the_device_is_refused_unless_allowed() {
        let mut cfg = run_design();
        cfg.couplings[0].ke = 1300.0;
        cfg.couplings[1].ke = 2000.0;
        assert_eq!(
            device_refusal(&cfg, SlotRequest::One, &caps(1500.0), false),
            None
        );
        let why = device_refusal(&cfg, SlotRequest::Two, &caps(1500.0), false).unwrap();
        assert!(
            why.contains("Ke = 2000 N/m") && why.contains("1500.0"),
            "{why}"
        );
        assert!(device_refusal(&cfg, SlotRequest::Any, &caps(1500.0), false).is_some());
        assert_eq!(
            device_refusal(&cfg, SlotRequest::Any, &caps(1500.0), true),
            None
        );
        // At the limit is within it.
        assert_eq!(
            device_refusal(&cfg, SlotRequest::Any, &caps(2000.0), false),
            None
        );
    }

    #[test]
    fn a_wave_impedance_above_the_devices_damping_is_refused_unless_allowed() {
        let mut cfg = run_design();
        let wave = |b: f64| sim::netloop::scheme::Scheme::Wave { b_ns_per_m: b };
        // caps(): 10 N·s/m of damping, stiffness ample.
        cfg.scheme = wave(33.0);
        let why = device_refusal(&cfg, SlotRequest::One, &caps(1e4), false).unwrap();
        assert!(why.contains("b = 33") && why.contains("10.0"), "{why}");
        assert_eq!(
            device_refusal(&cfg, SlotRequest::One, &caps(1e4), true),
            None
        );
        // Within (and at) the device's damping: taken.
        cfg.scheme = wave(10.0);
        assert_eq!(
            device_refusal(&cfg, SlotRequest::Any, &caps(1e4), false),
            None
        );
        // Raw and TDPA put no damper of their own on the device: the same be is taken.
        cfg.scheme = sim::netloop::scheme::Scheme::Raw;
        assert_eq!(
            device_refusal(&cfg, SlotRequest::Any, &caps(1e4), false),
            None
        );
    }
}
