//! The client's safety-stop decisions, sans-IO: 100 consecutive clamped ticks, a
//! device fault (the device's safety wrapper latched zero force after a speed above
//! its velocity limit, or a failed exchange: `sim::device::safety`), and the passivity
//! observer's energy below minus its threshold (thesis (1-8)). The wrapper acts on the
//! force; this monitor decides that the session stops. The tick loop feeds each
//! tick's values in and acts on the verdict (`session::tick_loop`).

use sim::device::DeviceFault;

/// Why a run is stopped for safety.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SafetyStop {
    /// The force was clamped at the device limit for this many ticks in a row.
    Clamped(u64),
    /// A device speed above the limit, m/s.
    Velocity(f64),
    /// The device's exchange failed.
    DeviceFailed,
    /// The passivity observer's energy (J) fell below minus the threshold (J).
    Passivity {
        /// The observer's energy, J.
        energy_j: f64,
        /// The threshold, J.
        threshold_j: f64,
    },
}

impl SafetyStop {
    /// The end text for a stop at `tick`.
    pub fn text(&self, tick: u64) -> String {
        match *self {
            SafetyStop::Clamped(n) => {
                format!("safety stop at tick {tick}: force clamped at the device limit for {n} ticks")
            }
            SafetyStop::Velocity(limit) => {
                format!("safety stop at tick {tick}: device velocity above the {limit} m/s limit")
            }
            SafetyStop::DeviceFailed => {
                format!("safety stop at tick {tick}: the device's exchange failed")
            }
            SafetyStop::Passivity {
                energy_j,
                threshold_j,
            } => format!(
                "safety stop at tick {tick}: passivity observer at {energy_j:.4} J, below -{threshold_j} J (the loop is generating energy)"
            ),
        }
    }
}

/// The safety monitor's limits and its one piece of state (the clamped run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyMonitor {
    clamp_ticks: u64,
    po_threshold_j: Option<f64>,
    clamped_run: u64,
}

impl SafetyMonitor {
    /// Stops after `clamp_ticks` clamped ticks in a row, on a device fault, and (when
    /// set) with the observer's energy below `-po_threshold_j`.
    pub fn new(clamp_ticks: u64, po_threshold_j: Option<f64>) -> Self {
        SafetyMonitor {
            clamp_ticks,
            po_threshold_j,
            clamped_run: 0,
        }
    }

    /// Counts this tick's clamp; true when the clamp stop fires on this tick (its
    /// row is flagged `FLAG_SAFETY_STOP`).
    pub fn clamped(&mut self, clamped: bool) -> bool {
        self.clamped_run = if clamped { self.clamped_run + 1 } else { 0 };
        self.clamped_run >= self.clamp_ticks
    }

    /// The verdict after a tick with the device's latched `fault` and observer
    /// energy `po_energy_j`; `clamp_stop` is what [`SafetyMonitor::clamped`] said.
    /// The device fault comes first, then the observer, then the clamp.
    pub fn verdict(
        &self,
        fault: Option<DeviceFault>,
        po_energy_j: f64,
        clamp_stop: bool,
    ) -> Option<SafetyStop> {
        if !clamp_stop {
            match fault {
                Some(DeviceFault::Velocity { limit_m_s, .. }) => {
                    return Some(SafetyStop::Velocity(limit_m_s))
                }
                Some(DeviceFault::Exchange) => return Some(SafetyStop::DeviceFailed),
                None => {}
            }
            if let Some(th) = self.po_threshold_j.filter(|&th| po_energy_j < -th) {
                return Some(SafetyStop::Passivity {
                    energy_j: po_energy_j,
                    threshold_j: th,
                });
            }
            return None;
        }
        Some(SafetyStop::Clamped(self.clamp_ticks))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_stop_fires_at_its_limit_and_not_below() {
        let mut m = SafetyMonitor::new(3, Some(1.0));
        assert_eq!(m.verdict(None, -0.99, false), None, "all within limits");
        let fast = DeviceFault::Velocity {
            limit_m_s: 2.0,
            speed_m_s: 2.01,
        };
        assert_eq!(
            m.verdict(Some(fast), 0.0, false),
            Some(SafetyStop::Velocity(2.0))
        );
        assert_eq!(
            m.verdict(Some(DeviceFault::Exchange), 0.0, false),
            Some(SafetyStop::DeviceFailed)
        );
        assert_eq!(
            m.verdict(None, -1.01, false),
            Some(SafetyStop::Passivity {
                energy_j: -1.01,
                threshold_j: 1.0
            })
        );
        // The clamp: 3 in a row, a free tick resets the count.
        assert!(!m.clamped(true));
        assert!(!m.clamped(true));
        assert!(!m.clamped(false));
        assert!(!m.clamped(true));
        assert!(!m.clamped(true));
        assert!(m.clamped(true));
        assert_eq!(m.verdict(None, 0.0, true), Some(SafetyStop::Clamped(3)));
        // Without a threshold the observer only records.
        let m = SafetyMonitor::new(3, None);
        assert_eq!(m.verdict(None, -1e9, false), None);
        assert!(SafetyStop::Clamped(100).text(7).contains("tick 7"));
        assert!(SafetyStop::Velocity(2.0).text(7).contains("2 m/s"));
    }
}
