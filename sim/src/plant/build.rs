//! Builds a runnable [`Device`] from a [`PlantSpec`].

use super::linear::{LinearDevice, LinearPlant};
use super::spec::{PlantError, PlantSpec};
use super::{Axis, Device};
use crate::phantom::nonlinear::PhantomNonlinear;

/// RK4 sub-steps per tick for the nonlinear PHANToM.
pub const NONLINEAR_SUBSTEPS: usize = 10;

/// Any device the loop can run. (Variants differ in size; both are built once per
/// run, so the size difference costs nothing per tick.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum AnyDevice {
    /// Independent linear plants per axis.
    Linear(LinearDevice),
    /// The nonlinear 3-DOF PHANToM.
    Nonlinear(Box<PhantomNonlinear>),
}

impl Device for AnyDevice {
    #[inline(always)]
    fn velocity(&self) -> [f64; 3] {
        match self {
            AnyDevice::Linear(d) => d.velocity(),
            AnyDevice::Nonlinear(d) => d.velocity(),
        }
    }

    #[inline(always)]
    fn step(&mut self, force_n: [f64; 3]) {
        match self {
            AnyDevice::Linear(d) => d.step(force_n),
            AnyDevice::Nonlinear(d) => d.step(force_n),
        }
    }
}

/// Builds the device for `spec` with period `period_s` on the active `axes`.
pub fn build_device(
    spec: &PlantSpec,
    period_s: f64,
    axes: [bool; 3],
) -> Result<AnyDevice, PlantError> {
    if let PlantSpec::Nonlinear = spec {
        let d = PhantomNonlinear::new(period_s, NONLINEAR_SUBSTEPS, axes)
            .map_err(|e| PlantError::Nonlinear(e.to_string()))?;
        return Ok(AnyDevice::Nonlinear(Box::new(d)));
    }
    let mut plants: [Option<LinearPlant>; 3] = [None, None, None];
    for a in Axis::ALL {
        if axes[a.index()] {
            let tf = spec.velocity_tf_on(a);
            plants[a.index()] = Some(
                LinearPlant::new(&tf, period_s)
                    .ok_or_else(|| PlantError::NotStrictlyProper(spec.name()))?,
            );
        }
    }
    Ok(AnyDevice::Linear(LinearDevice::new(plants)))
}
