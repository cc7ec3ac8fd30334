//! The server's force-path delay lines (issue #14), lockstep only: an uplink line of
//! `u_i` ticks delays user i's coupling force `Y_i` on its way into the VE, a
//! downlink line of `w_i` ticks delays the VE force `C_i` on its way to user i.
//!
//! They are the offline model's own [`DelayLine`]s (`sim::netloop::offline`), pushed
//! once per VE tick in the same order (Y into the uplink lines, the VE step, C into
//! the downlink lines), so a lockstep run with them equals the offline model with
//! the same `LoopConfig::uplink`/`downlink` bit for bit. The relay's cross path is
//! then `LoopConfig::cross_delays` long. Zero-length lines return their input, so
//! u = w = 0 is the plain relay.

use sim::netloop::delay::DelayLine;
use sim::netloop::LoopConfig;

/// The four lines of one session.
#[derive(Debug, Clone)]
pub struct ForcePathLines {
    uplink: [DelayLine; 2],
    downlink: [DelayLine; 2],
}

impl ForcePathLines {
    /// Lines of `cfg.uplink` and `cfg.downlink` ticks, all zeros.
    pub fn new(cfg: &LoopConfig) -> ForcePathLines {
        ForcePathLines {
            uplink: cfg.uplink.map(DelayLine::new),
            downlink: cfg.downlink.map(DelayLine::new),
        }
    }

    /// The uplink delays u₁, u₂, ticks.
    pub fn uplink_ticks(&self) -> [usize; 2] {
        [self.uplink[0].delay(), self.uplink[1].delay()]
    }

    /// The downlink delays w₁, w₂, ticks.
    pub fn downlink_ticks(&self) -> [usize; 2] {
        [self.downlink[0].delay(), self.downlink[1].delay()]
    }

    /// True when every line has length 0.
    pub fn is_empty(&self) -> bool {
        self.uplink_ticks() == [0, 0] && self.downlink_ticks() == [0, 0]
    }

    /// VE tick `m`: pushes user `i`'s `Y_i[m]` and returns the `Y_i[m − u_i]` the VE
    /// uses (zeros before tick `u_i`).
    #[inline]
    pub fn up(&mut self, i: usize, y: [f64; 3]) -> [f64; 3] {
        self.uplink[i].push(y)
    }

    /// The client tick of the `Y_i` the VE uses at VE tick `m` (None before `u_i`).
    pub fn up_tick(&self, i: usize, m: u64) -> Option<u64> {
        m.checked_sub(self.uplink[i].delay() as u64)
    }

    /// VE tick `m`: pushes the VE's `C_i[m]` and returns the `C_i[m − w_i]` user i
    /// applies at its tick `m` (zeros before tick `w_i`).
    #[inline]
    pub fn down(&mut self, i: usize, c: [f64; 3]) -> [f64; 3] {
        self.downlink[i].push(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim::plant::{Axis, PlantSpec};

    #[test]
    fn lines_delay_by_their_lengths() {
        let mut cfg = LoopConfig::symmetric(
            PlantSpec::Thesis(Axis::X),
            0.01,
            1,
            1.0,
            5.0,
            30.0,
            0.0,
            1.0,
        );
        cfg.uplink = [2, 0];
        cfg.downlink = [0, 3];
        let mut l = ForcePathLines::new(&cfg);
        assert!(!l.is_empty());
        let mut up0 = Vec::new();
        let mut down1 = Vec::new();
        for m in 0..6 {
            let v = [m as f64 + 1.0, 0.0, 0.0];
            up0.push(l.up(0, v)[0]);
            assert_eq!(l.up(1, v), v);
            assert_eq!(l.down(0, v), v);
            down1.push(l.down(1, v)[0]);
        }
        assert_eq!(up0, [0.0, 0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(down1, [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
        assert_eq!(l.up_tick(0, 1), None);
        assert_eq!(l.up_tick(0, 5), Some(3));
        assert_eq!(l.up_tick(1, 0), Some(0));
        let none = ForcePathLines::new(&LoopConfig {
            uplink: [0, 0],
            downlink: [0, 0],
            ..cfg
        });
        assert!(none.is_empty());
    }
}
