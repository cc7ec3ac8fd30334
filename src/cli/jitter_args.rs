//! Tick-domain jitter flags of the cross path (`sim::netloop::jitter`), shared by
//! `run`, `server` and `simulate`.

use anyhow::Result;
use clap::Args;

/// Tick-domain jitter of the cross path (`sim::netloop::jitter`).
#[derive(Debug, Clone, Default, Args)]
pub struct JitterArgs {
    /// Tick-domain jitter of the relayed velocity: uniform:MAX or
    /// halfnormal:SIGMA,MAX (ticks); none by default.
    #[arg(long)]
    pub tick_jitter: Option<String>,
    /// Seed of the tick-domain jitter.
    #[arg(long, default_value_t = 1)]
    pub jitter_seed: u64,
    /// Jitter policy: a playout buffer of D ticks (D >= the delay); default hold-last.
    #[arg(long)]
    pub playout: Option<u32>,
}

impl JitterArgs {
    /// The jitter these flags describe.
    pub fn to_jitter(&self) -> Result<Option<sim::netloop::jitter::TickJitter>> {
        use sim::netloop::jitter::{JitterDist, JitterPolicy, TickJitter};
        Ok(match &self.tick_jitter {
            None => self.playout.map(|d| TickJitter {
                // A playout buffer without synthetic jitter: in real time it absorbs
                // the network's jitter; in lockstep it is a constant delay D.
                dist: JitterDist::Uniform { max_ticks: 0 },
                seed: self.jitter_seed,
                policy: JitterPolicy::Playout { delay_ticks: d },
            }),
            Some(s) => Some(TickJitter {
                dist: JitterDist::parse(s)?,
                seed: self.jitter_seed,
                policy: match self.playout {
                    None => JitterPolicy::HoldLast,
                    Some(d) => JitterPolicy::Playout { delay_ticks: d },
                },
            }),
        })
    }

    /// These flags for a child process.
    pub fn to_flags(&self) -> Vec<String> {
        let mut f = Vec::new();
        if let Some(j) = &self.tick_jitter {
            f.push(format!("--tick-jitter={j}"));
            f.push(format!("--jitter-seed={}", self.jitter_seed));
        }
        if let Some(d) = self.playout {
            f.push(format!("--playout={d}"));
        }
        f
    }
}
