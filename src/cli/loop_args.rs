//! Loop parameters shared by `predict`, `simulate` and `run`.

use anyhow::{Context, Result};
use clap::Args;
use sim::netloop::{ForceProfile, LoopConfig};
use sim::plant::PlantSpec;

/// Parameters of the two-user loop (thesis defaults).
#[derive(Debug, Clone, Args)]
pub struct LoopArgs {
    /// VE spring k, N/m.
    #[arg(long, allow_negative_numbers = true)]
    pub k: f64,
    /// VE damper b, N·s/m (0 = spring only).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub b: f64,
    /// Coupling spring Ke, N/m.
    #[arg(long, allow_negative_numbers = true)]
    pub ke: f64,
    /// Coupling damper be, N·s/m.
    #[arg(long, allow_negative_numbers = true)]
    pub be: f64,
    /// Cross-path delay d in ticks (both directions).
    #[arg(long, default_value_t = 1)]
    pub delay: usize,
    /// Delay seen by user 2 (d12), if different from --delay.
    #[arg(long)]
    pub delay2: Option<usize>,
    /// Plant input gain Ks.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub ks: f64,
    /// Sample period T, s.
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    pub period: f64,
    /// Plant: thesis-x|y|z, derived-x|y|z, first-order[:K,m,b], tf:NUM/DEN, nonlinear.
    #[arg(long, default_value = "thesis-x")]
    pub plant: String,
}

impl LoopArgs {
    /// The thesis loop for these parameters (R₁ = +1 N, R₂ = −1 N steps at tick 0).
    pub fn to_config(&self) -> Result<LoopConfig> {
        let plant = PlantSpec::parse(&self.plant).context("--plant")?;
        let mut cfg = LoopConfig::symmetric(
            plant,
            self.period,
            self.delay,
            self.ke,
            self.be,
            self.k,
            self.b,
            self.ks,
        );
        if let Some(d2) = self.delay2 {
            cfg.delays[1] = d2;
        }
        cfg.validate().context("invalid loop parameters")?;
        Ok(cfg)
    }
}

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

/// Parses a force profile: `step:A[@TICK]`, `ramp:SLOPE[@TICK]`, `sine:A,HZ[,PHASE]`.
pub fn parse_profile(s: &str) -> Result<ForceProfile> {
    let num = |t: &str| -> Result<f64> {
        let v: f64 = t
            .trim()
            .parse()
            .with_context(|| format!("bad number '{t}'"))?;
        anyhow::ensure!(v.is_finite(), "'{t}' is not finite");
        Ok(v)
    };
    let (kind, rest) = s
        .split_once(':')
        .with_context(|| format!("profile '{s}': expected KIND:PARAMS"))?;
    let (params, tick) = match rest.split_once('@') {
        Some((p, t)) => (
            p,
            t.parse::<u64>()
                .with_context(|| format!("bad tick '{t}'"))?,
        ),
        None => (rest, 0),
    };
    Ok(match kind {
        "step" => ForceProfile::Step {
            amplitude_n: num(params)?,
            start_tick: tick,
        },
        "ramp" => ForceProfile::Ramp {
            slope_n_per_s: num(params)?,
            start_tick: tick,
        },
        "sine" => {
            let v: Vec<&str> = params.split(',').collect();
            anyhow::ensure!(v.len() == 2 || v.len() == 3, "sine:A,HZ[,PHASE]");
            ForceProfile::Sine {
                amplitude_n: num(v[0])?,
                freq_hz: num(v[1])?,
                phase_rad: if v.len() == 3 { num(v[2])? } else { 0.0 },
            }
        }
        other => anyhow::bail!(
            "unknown profile kind '{other}' (step, ramp, sine, or a CSV via --profile-csv)"
        ),
    })
}
