//! The human force profiles R₁, R₂ (`--profile1`, `--profile2`), shared by `run`,
//! `server` and `simulate`.

use anyhow::{Context, Result};
use clap::Args;
use sim::netloop::ForceProfile;

/// Default profile of user 1: a +1 N step at tick 0 (the thesis's R₁).
pub const DEFAULT_PROFILE1: &str = "step:1";
/// Default profile of user 2: a −1 N step at tick 0 (the thesis's R₂).
pub const DEFAULT_PROFILE2: &str = "step:-1";

/// The human force profiles (flags).
#[derive(Debug, Clone, Default, Args)]
pub struct ProfileArgs {
    /// User 1's human force: step:A[@TICK], ramp:SLOPE[@TICK], sine:A,HZ[,PHASE]
    /// [default: step:1].
    #[arg(long)]
    pub profile1: Option<String>,
    /// User 2's human force [default: step:-1].
    #[arg(long)]
    pub profile2: Option<String>,
}

impl ProfileArgs {
    /// The profile strings with the defaults applied.
    pub fn resolve(&self) -> [String; 2] {
        [
            self.profile1
                .clone()
                .unwrap_or_else(|| DEFAULT_PROFILE1.into()),
            self.profile2
                .clone()
                .unwrap_or_else(|| DEFAULT_PROFILE2.into()),
        ]
    }

    /// The flags given on the command line.
    pub fn given(&self) -> Vec<&'static str> {
        [
            ("--profile1", self.profile1.is_some()),
            ("--profile2", self.profile2.is_some()),
        ]
        .into_iter()
        .filter_map(|(f, on)| on.then_some(f))
        .collect()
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
