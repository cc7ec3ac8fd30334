//! The device boundary: what the loop needs from a haptic device, whatever it is.
//!
//! [`HapticDevice`] is modelled on CHAI3D's `cGenericHapticDevice` and OpenHaptics'
//! HDAPI: a device describes itself ([`DeviceInfo`], CHAI3D's `cHapticDeviceInfo`,
//! HDAPI's `hdGet` of `HD_NOMINAL_MAX_FORCE`, `HD_NOMINAL_MAX_STIFFNESS`,
//! `HD_NOMINAL_MAX_DAMPING`, `HD_USABLE_WORKSPACE_DIMENSIONS`, the update rate), is
//! opened, calibrated, has its forces enabled and is closed, and once per tick
//! exchanges one force command for one sample ([`HapticDevice::exchange`]).
//!
//! Every device the loop drives goes through one [`safety::SafeDevice`], which
//! holds the device-side protections (force clamp, impulse limit per tick, velocity
//! limit, stale-command fade, the ramp on enable, zero force on drop); see
//! `docs/devices.md` for which protections are the device's and which the network's.
//!
//! Implementations here: [`simulated::SimulatedDevice`] (the thesis's linear plants
//! and the nonlinear PHANToM), and the replay device ([`replay`]: a recorded hand's
//! force played into the recording's plant). They are sans-IO: `exchange` takes the tick number and reads no clock; a real
//! driver lives outside `sim` (`docs/devices.md`, "A real driver").

pub mod info;
pub mod replay;
pub mod safety;
pub mod simulated;
pub mod stable_limits;

pub use info::{Clocking, DeviceInfo};
pub use replay::{RecordedHand, ReplayError};
pub use safety::{Applied, DeviceFault, SafeDevice, SafetyLimits};
pub use simulated::SimulatedDevice;

/// What a device reports at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeviceSample {
    /// Tool position per Cartesian axis, m, where the device gives it (a velocity
    /// plant gives none).
    pub position_m: Option<[f64; 3]>,
    /// Tool velocity per Cartesian axis, m/s, where the device gives it.
    pub velocity_m_s: Option<[f64; 3]>,
    /// Button states, bit i = button i pressed.
    pub buttons: u32,
}

/// Why a device call failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeviceError {
    /// A call that needs an open device on a closed one.
    #[error("device is not open")]
    NotOpen,
    /// `open` on a device that is already open.
    #[error("device is already open")]
    AlreadyOpen,
    /// The device gave no velocity and no position, so the loop has no sample.
    #[error("device gave neither a velocity nor a position")]
    NoMotion,
    /// The recorded hand has no sample for this tick.
    #[error("recorded hand ends at tick {len}; tick {tick} asked for")]
    ReplayEnded {
        /// The tick asked for.
        tick: u64,
        /// Ticks in the recording.
        len: u64,
    },
    /// A driver's own error, in its words.
    #[error("driver: {0}")]
    Driver(String),
}

/// A haptic device seen from the loop: one force command in, one sample out, per
/// tick. The call order is `open`, optionally `calibrate`, `enable_forces(true)`,
/// then `exchange` once per tick, then `close` (which commands zero force first).
///
/// `exchange(n, F)` holds `F` (N per axis) on the device over tick n, i.e. over
/// `[nT, (n+1)T]`, and returns the sample at the start of tick n + 1; `open` returns
/// the sample at tick 0. So the loop reads `X[n]` before it computes `F[n]`, as in
/// steps 1 and 6 of the thesis loop, and a driver-paced device (HDAPI's scheduler)
/// maps onto it one callback per tick: read the sample, command the force.
///
/// Implementations must not allocate in `exchange`: it runs inside the 1 kHz loop.
pub trait HapticDevice: Send {
    /// What the device is and what it can do.
    fn info(&self) -> &DeviceInfo;
    /// Opens the device (forces disabled) and returns the sample at tick 0.
    fn open(&mut self) -> Result<DeviceSample, DeviceError>;
    /// Calibrates the encoders (a no-op for a device that needs none).
    fn calibrate(&mut self) -> Result<(), DeviceError>;
    /// Enables (true) or disables (false) the motors. While disabled every commanded
    /// force is replaced by zero. The ramp on enable is the [`SafeDevice`]'s.
    fn enable_forces(&mut self, on: bool) -> Result<(), DeviceError>;
    /// One tick: holds `force_n` (N per axis) over tick `tick` and returns the
    /// sample at the start of the next tick.
    fn exchange(&mut self, tick: u64, force_n: [f64; 3]) -> Result<DeviceSample, DeviceError>;
    /// Commands zero force, disables the motors and closes the device.
    fn close(&mut self) -> Result<(), DeviceError>;
}
