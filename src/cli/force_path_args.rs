//! `--uplink-ticks`/`--downlink-ticks` of the loop that runs (`server`, `run`,
//! `simulate`; issue #14): the server's lockstep delay lines per user and direction,
//! and the same delays in the offline model (`sim::netloop::offline`). `predict`,
//! `design` and `margin` take the same flags in [`super::delay_args::DelayArgs`].

use anyhow::Result;
use clap::Args;

/// Force-path delays of the loop, ticks.
#[derive(Debug, Clone, Default, Args)]
pub struct ForcePathArgs {
    /// Uplink delay u, ticks (a delay line on user i's Y on its way into the VE; over
    /// the network: lockstep only): `U` for both users or `U1,U2`. The cross path
    /// becomes d + u_j + w_i.
    #[arg(long, value_parser = super::delay_args::parse_pair)]
    pub uplink_ticks: Option<[usize; 2]>,
    /// Downlink delay w, ticks (a delay line on the VE force on its way to user i;
    /// over the network: lockstep only): `W` for both users or `W1,W2`.
    #[arg(long, value_parser = super::delay_args::parse_pair)]
    pub downlink_ticks: Option<[usize; 2]>,
}

impl ForcePathArgs {
    /// Sets `cfg.uplink`/`cfg.downlink` from the flags (unset flags leave them).
    pub fn apply(&self, cfg: &mut sim::netloop::LoopConfig) {
        if let Some(u) = self.uplink_ticks {
            cfg.uplink = u;
        }
        if let Some(w) = self.downlink_ticks {
            cfg.downlink = w;
        }
    }

    /// True when a flag asks for a nonzero delay.
    pub fn any(&self) -> bool {
        self.uplink_ticks.is_some_and(|u| u != [0, 0])
            || self.downlink_ticks.is_some_and(|w| w != [0, 0])
    }

    /// The flags for a spawned process (`--uplink-ticks=U1,U2` ...).
    pub fn to_flags(&self) -> Vec<String> {
        let mut f = Vec::new();
        for (name, v) in [
            ("--uplink-ticks", self.uplink_ticks),
            ("--downlink-ticks", self.downlink_ticks),
        ] {
            if let Some([a, b]) = v {
                f.push(format!("{name}={a},{b}"));
            }
        }
        f
    }

    /// Refuses the flags outside lockstep (`mode` is `lockstep` or `realtime`).
    pub fn check_mode(&self, mode: &str) -> Result<()> {
        anyhow::ensure!(
            !self.any() || mode == "lockstep",
            "--uplink-ticks/--downlink-ticks are server-side delay lines of a lockstep run; \
             in real time the network's own delay is the force path (--netem-up/--netem-down)"
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_round_trip_and_mode_rule() {
        let a = ForcePathArgs {
            uplink_ticks: Some([2, 3]),
            downlink_ticks: None,
        };
        assert_eq!(a.to_flags(), vec!["--uplink-ticks=2,3".to_string()]);
        assert!(a.any());
        assert!(a.check_mode("lockstep").is_ok());
        assert!(a.check_mode("realtime").is_err());
        let zero = ForcePathArgs {
            uplink_ticks: Some([0, 0]),
            downlink_ticks: Some([0, 0]),
        };
        assert!(!zero.any());
        assert!(zero.check_mode("realtime").is_ok());
        let mut cfg = sim::netloop::LoopConfig::symmetric(
            sim::plant::PlantSpec::Thesis(sim::plant::Axis::X),
            0.01,
            1,
            1.0,
            5.0,
            30.0,
            0.0,
            1.0,
        );
        a.apply(&mut cfg);
        assert_eq!((cfg.uplink, cfg.downlink), ([2, 3], [0, 0]));
    }
}
