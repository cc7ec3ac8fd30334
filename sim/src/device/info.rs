//! What a device says about itself ([`DeviceInfo`]) and who keeps its time
//! ([`Clocking`]).

use serde::{Deserialize, Serialize};

/// Who paces the device's ticks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Clocking {
    /// Our pacer (real time) or the lockstep protocol (one tick per VE force) calls
    /// [`super::HapticDevice::exchange`] once per tick; the simulated and replayed
    /// devices, and any device whose driver accepts a command at any time.
    Paced,
    /// The driver calls back every period (OpenHaptics' servo scheduler, CHAI3D's
    /// haptic thread on some devices): the loop's tick runs inside the callback, and
    /// a callback whose tick found no new command is a stale command
    /// ([`super::SafeDevice::exchange_held`]).
    DriverPaced {
        /// The driver's callback period, s.
        period_s: f64,
    },
}

/// A device's description and capabilities (CHAI3D's `cHapticDeviceInfo`, HDAPI's
/// nominal values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeviceInfo {
    /// Model name.
    pub model: String,
    /// Translational degrees of freedom (1 to 3).
    pub dof: u8,
    /// Largest force the device may be commanded per axis, N.
    pub max_force_n: f64,
    /// Largest wall stiffness the device renders stably at its nominal rate, N/m
    /// ([`super::stable_limits`]).
    pub max_stiffness_n_per_m: f64,
    /// Largest wall damping the device renders stably at its nominal rate, N·s/m.
    pub max_damping_n_s_per_m: f64,
    /// Usable workspace, full extent per axis, m.
    pub workspace_m: [f64; 3],
    /// Nominal update rate, Hz.
    pub nominal_rate_hz: f64,
    /// Who paces the ticks.
    pub clocking: Clocking,
}

/// Peak force of the PHANToM Premium 1.5, N (its data sheet; the loop's clamp).
pub const PHANTOM_PEAK_FORCE_N: f64 = 8.5;

/// Usable workspace of the PHANToM Premium 1.5, m (data sheet: 381 × 267 × 191 mm).
pub const PHANTOM_WORKSPACE_M: [f64; 3] = [0.381, 0.267, 0.191];

/// Nominal servo rate of the PHANToM under OpenHaptics, Hz.
pub const PHANTOM_NOMINAL_RATE_HZ: f64 = 1000.0;
