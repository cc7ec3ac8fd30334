//! Device plants: anything that takes a held force per axis and yields a velocity
//! sample per axis, one tick at a time. Linear plants are ZOH-discretized transfer
//! functions; the nonlinear PHANToM lives in [`crate::phantom::nonlinear`].

pub mod build;
pub mod linear;
pub mod spec;

pub use build::{build_device, build_device_first_order_hold, AnyDevice};
pub use linear::{LinearDevice, LinearPlant};
pub use spec::{PlantError, PlantSpec};

/// Cartesian axis of the device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Axis {
    /// x axis (index 0).
    X,
    /// y axis (index 1).
    Y,
    /// z axis (index 2).
    Z,
}

impl Axis {
    /// All three axes in order.
    pub const ALL: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];

    /// Index 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// Lower-case suffix used in CSV columns: `x`, `y`, `z`.
    pub fn suffix(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

/// A plant model's per-tick step: velocity out (m/s), held force in (N). This is
/// the model inside a [`crate::device::SimulatedDevice`]; the loop drives devices
/// through [`crate::device::HapticDevice`].
///
/// Implementations must not allocate in `velocity` or `step`: they run inside the
/// 1 kHz loop.
pub trait Device: Send {
    /// Velocity sample `X[n]` in m/s for x, y, z, read at the start of tick `n`
    /// (before the tick's force is applied). Inactive axes report 0.
    fn velocity(&self) -> [f64; 3];
    /// Advances the device by one tick, with `force_n` (N per axis) held constant over
    /// the tick (zero-order hold).
    fn step(&mut self, force_n: [f64; 3]);
}
