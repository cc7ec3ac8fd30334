//! Conversion between the wire [`SessionConfig`] and the simulator's
//! [`sim::netloop::LoopConfig`]. Both the server and the clients build their loop
//! from the same wire config with this one function, so they cannot disagree.

use crate::message::{Axes, HumanForceProfile, ProfileKind, SessionConfig, TimingMode};
use sim::netloop::{Coupling, ForceProfile, LoopConfig, Ve, PHANTOM_MAX_FORCE_N};
use sim::plant::PlantSpec;

/// Why a wire config cannot become a loop config.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConvertError {
    /// The plant name is not known.
    #[error(transparent)]
    Plant(#[from] sim::plant::PlantError),
    /// The loop parameters are invalid.
    #[error(transparent)]
    Config(#[from] sim::netloop::config::ConfigError),
    /// A CSV profile needs its samples, which only the client has.
    #[error("user {0} has a CSV force profile: pass the samples")]
    CsvNeeded(usize),
}

fn profile_to_sim(
    p: &HumanForceProfile,
    csv: Option<&[f64]>,
    user: usize,
) -> Result<ForceProfile, ConvertError> {
    Ok(match p.kind {
        ProfileKind::Step => ForceProfile::Step {
            amplitude_n: p.amplitude_n,
            start_tick: p.start_tick,
        },
        ProfileKind::Ramp => ForceProfile::Ramp {
            slope_n_per_s: p.slope_n_per_s,
            start_tick: p.start_tick,
        },
        ProfileKind::Sine => ForceProfile::Sine {
            amplitude_n: p.amplitude_n,
            freq_hz: p.freq_hz,
            phase_rad: p.phase_rad,
        },
        ProfileKind::Csv => {
            ForceProfile::Samples(csv.ok_or(ConvertError::CsvNeeded(user))?.to_vec())
        }
    })
}

/// Builds the loop config. `csv[i]` supplies user i's samples for a CSV profile
/// (the server, which never needs R, may pass zeros of the right kind via
/// [`to_loop_config_server`]). The force is clamped at the PHANToM's 8.5 N.
pub fn to_loop_config(
    w: &SessionConfig,
    csv: [Option<&[f64]>; 2],
) -> Result<LoopConfig, ConvertError> {
    let plant = PlantSpec::parse(&w.plant)?;
    let d = w.delay_ticks as usize;
    let cfg = LoopConfig {
        plants: [plant.clone(), plant],
        period_s: w.period_s,
        delays: [d, d],
        couplings: [Coupling { ke: w.ke, be: w.be }; 2],
        ve: Ve { k: w.k, b: w.b },
        ks: w.ks,
        axes: w.axes.to_bools(),
        profiles: [
            profile_to_sim(&w.profiles[0], csv[0], 0)?,
            profile_to_sim(&w.profiles[1], csv[1], 1)?,
        ],
        force_limit_n: Some(PHANTOM_MAX_FORCE_N),
    };
    cfg.validate()?;
    Ok(cfg)
}

/// The server's view: CSV profiles become empty sample lists (the server never
/// evaluates R).
pub fn to_loop_config_server(w: &SessionConfig) -> Result<LoopConfig, ConvertError> {
    let empty: &[f64] = &[];
    to_loop_config(w, [Some(empty), Some(empty)])
}

/// Builds a wire config from a symmetric loop config.
pub fn from_loop_config(c: &LoopConfig, timing: TimingMode, duration_ticks: u64) -> SessionConfig {
    let prof = |p: &ForceProfile| match p {
        ForceProfile::Step {
            amplitude_n,
            start_tick,
        } => HumanForceProfile::step(*amplitude_n, *start_tick),
        ForceProfile::Ramp {
            slope_n_per_s,
            start_tick,
        } => HumanForceProfile::ramp(*slope_n_per_s, *start_tick),
        ForceProfile::Sine {
            amplitude_n,
            freq_hz,
            phase_rad,
        } => HumanForceProfile::sine(*amplitude_n, *freq_hz, *phase_rad),
        ForceProfile::Samples(v) => {
            let mut bytes = Vec::with_capacity(v.len() * 8);
            for x in v {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
            HumanForceProfile::csv(crate::hash::fnv1a64(&bytes), v.len() as u64)
        }
    };
    SessionConfig {
        plant: c.plants[0].name(),
        period_s: c.period_s,
        delay_ticks: c.delays[0] as u32,
        ke: c.couplings[0].ke,
        be: c.couplings[0].be,
        k: c.ve.k,
        b: c.ve.b,
        ks: c.ks,
        axes: Axes::from_bools(c.axes),
        timing,
        duration_ticks,
        profiles: [prof(&c.profiles[0]), prof(&c.profiles[1])],
    }
}
