//! The replay device, in the spirit of HAPI's `PlaybackHapticsDevice`: a recorded
//! human hand played into the loop again, so the same hand can be tried against
//! another coupling, delay or scheme.
//!
//! **What "replay" means in a closed loop.** A recording holds the hand's force
//! `R[n]` and the device's motion `X[n]`, and the motion is the loop's response to
//! the force. Playing back `X` regardless of the force (HAPI's playback of positions)
//! opens the loop: no coupling could destabilise it, and `check` would have nothing
//! to judge. So here the replay plays back the recorded **force**: the device is the
//! recording's plant model, and the recorded `R[n]` is that user's force profile,
//! sample by sample (the last sample held). With the recording's own coupling, delay
//! and plant the loop then reproduces the recorded `X` (bit for bit for a lockstep
//! recording, which equals the offline loop); with another coupling the same hand
//! drives a new closed loop, which `predict` predicts and `check` classifies as
//! usual. The hand does not react to what it feels — the recorded force is an
//! exogenous input, as the thesis's step profiles are.
//!
//! Sans-IO: the caller reads the recording (`hapticnet` does, for `--plant
//! replay:DIR[:user]`) and hands the samples here.

use crate::netloop::config::{ForceProfile, LoopConfig};
use crate::plant::PlantSpec;

/// Why a recorded hand cannot be played into a loop.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// The recording has no rows for the user.
    #[error("the recording of user {0} has no rows")]
    Empty(usize),
    /// A recorded force is not finite.
    #[error("user {user}'s recorded force at tick {tick} is not finite")]
    NotFinite {
        /// User, 1 or 2.
        user: usize,
        /// Tick.
        tick: usize,
    },
    /// The loop's period differs from the recording's: the samples are per tick.
    #[error("the recording ran at T = {recorded} s, the loop at T = {asked} s: a recorded hand is replayed at its own period")]
    Period {
        /// The recording's period, s.
        recorded: f64,
        /// The loop's, s.
        asked: f64,
    },
    /// User index other than 1 or 2.
    #[error("user must be 1 or 2 (got {0})")]
    BadUser(usize),
}

/// One user's recorded hand: the plant it moved and the force it applied per tick.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedHand {
    /// User, 1 or 2.
    pub user: usize,
    /// The recording's plant for this user.
    pub plant: PlantSpec,
    /// The recording's period, s.
    pub period_s: f64,
    /// `R[n]`, N, one per recorded tick (the x axis; the loop applies one R to every
    /// active axis).
    pub r_n: Vec<f64>,
}

impl RecordedHand {
    /// User `user` (1 or 2) of a recording whose config is `recorded` and whose
    /// recorded forces are `r_n`.
    pub fn new(recorded: &LoopConfig, user: usize, r_n: Vec<f64>) -> Result<Self, ReplayError> {
        if !(1..=2).contains(&user) {
            return Err(ReplayError::BadUser(user));
        }
        if r_n.is_empty() {
            return Err(ReplayError::Empty(user));
        }
        if let Some(tick) = r_n.iter().position(|r| !r.is_finite()) {
            return Err(ReplayError::NotFinite { user, tick });
        }
        Ok(RecordedHand {
            user,
            plant: recorded.plants[user - 1].clone(),
            period_s: recorded.period_s,
            r_n,
        })
    }

    /// Plays this hand into `cfg`: its user gets the recording's plant and the
    /// recorded force as its profile. The period must be the recording's.
    pub fn apply(&self, cfg: &mut LoopConfig) -> Result<(), ReplayError> {
        if cfg.period_s != self.period_s {
            return Err(ReplayError::Period {
                recorded: self.period_s,
                asked: cfg.period_s,
            });
        }
        cfg.plants[self.user - 1] = self.plant.clone();
        cfg.profiles[self.user - 1] = ForceProfile::Samples(self.r_n.clone());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::netloop::simulate;

    fn thesis(be: f64) -> LoopConfig {
        LoopConfig::symmetric(
            PlantSpec::parse("thesis-x").unwrap(),
            0.01,
            1,
            1.0,
            be,
            30.0,
            0.0,
            1.0,
        )
    }

    fn hands(rec: &LoopConfig, ticks: u64) -> [RecordedHand; 2] {
        let tr = simulate(rec, ticks).unwrap();
        [(1, &tr.user1), (2, &tr.user2)].map(|(u, rows)| {
            RecordedHand::new(rec, u, rows.iter().map(|r| r.r[0]).collect()).unwrap()
        })
    }

    #[test]
    fn the_same_coupling_reproduces_the_recorded_motion_bit_for_bit() {
        let mut rec = thesis(14.8);
        rec.profiles[0] = ForceProfile::Sine {
            amplitude_n: 0.7,
            freq_hz: 0.3,
            phase_rad: 0.1,
        };
        let recorded = simulate(&rec, 2000).unwrap();
        let mut cfg = thesis(14.8);
        for h in hands(&rec, 2000) {
            h.apply(&mut cfg).unwrap();
        }
        let replayed = simulate(&cfg, 2000).unwrap();
        for (a, b) in recorded.user1.iter().zip(&replayed.user1) {
            assert_eq!(a.x[0].to_bits(), b.x[0].to_bits(), "tick {}", a.tick);
        }
        // Another coupling: the same hand, another motion.
        let mut other = thesis(15.5);
        for h in hands(&rec, 2000) {
            h.apply(&mut other).unwrap();
        }
        let moved = simulate(&other, 2000).unwrap();
        assert!(moved
            .user1
            .iter()
            .zip(&recorded.user1)
            .any(|(a, b)| a.x[0] != b.x[0]));
    }

    #[test]
    fn bad_recordings_and_periods_are_errors() {
        let rec = thesis(14.8);
        assert_eq!(
            RecordedHand::new(&rec, 3, vec![1.0]),
            Err(ReplayError::BadUser(3))
        );
        assert_eq!(
            RecordedHand::new(&rec, 1, vec![]),
            Err(ReplayError::Empty(1))
        );
        assert_eq!(
            RecordedHand::new(&rec, 2, vec![0.0, f64::NAN]),
            Err(ReplayError::NotFinite { user: 2, tick: 1 })
        );
        let h = RecordedHand::new(&rec, 1, vec![1.0]).unwrap();
        let mut fast = thesis(14.8);
        fast.period_s = 0.001;
        assert!(matches!(
            h.apply(&mut fast),
            Err(ReplayError::Period { .. })
        ));
    }
}
