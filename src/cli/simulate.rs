//! `hapticnet simulate`: the offline trajectory as CSV in the recording format.

use super::loop_args::LoopArgs;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub loop_args: LoopArgs,
    /// The human force profiles (default: the thesis's ±1 N steps at tick 0).
    #[command(flatten)]
    pub profiles: super::profile_args::ProfileArgs,
    #[command(flatten)]
    pub jitter: super::loop_args::JitterArgs,
    /// Force-path delays (issue #14), as a lockstep server's delay lines make them.
    #[command(flatten)]
    pub force_path: super::force_path_args::ForcePathArgs,
    /// How the human force R enters the plant between ticks: `per-tick` (held, the
    /// default and what every networked run does) or `linear` (the continuous ramp of
    /// (4-58): R goes linearly across each tick; linear plants, no force clamp).
    #[arg(long, value_enum, default_value_t = RHold::PerTick)]
    pub r_hold: RHold,
    /// Number of ticks to simulate.
    #[arg(long, default_value_t = 3000)]
    pub ticks: u64,
    /// Output directory: user1.csv, user2.csv, server.csv are written there.
    #[arg(long, default_value = "out/simulate")]
    pub out: PathBuf,
}

/// `--r-hold`: [`sim::netloop::ForceHold`] on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RHold {
    /// R held per tick (zero-order hold).
    PerTick,
    /// R linear across each tick (first-order hold of the continuous profile).
    Linear,
}

/// Runs `simulate`.
pub fn run(a: &SimulateArgs) -> Result<std::process::ExitCode> {
    let l = a.loop_args.resolve()?;
    if let super::loop_args::CouplingSource::Designed(note) = &l.coupling_source {
        println!("{note}");
    }
    let mut cfg = l.to_config()?;
    let [p1, p2] = a.profiles.resolve();
    cfg.profiles = [
        super::profile_args::parse_profile(&p1).context("--profile1")?,
        super::profile_args::parse_profile(&p2).context("--profile2")?,
    ];
    super::replay_plant::apply(&l.plant, &mut cfg)?;
    cfg.jitter = a.jitter.to_jitter()?;
    a.force_path.apply(&mut cfg);
    cfg.force_hold = match a.r_hold {
        RHold::PerTick => sim::netloop::ForceHold::PerTick,
        RHold::Linear => sim::netloop::ForceHold::Linear,
    };
    cfg.validate()?;
    let max = sim::netloop::config::MAX_RUN_TICKS;
    anyhow::ensure!(a.ticks <= max, "--ticks {}: at most {max}", a.ticks);
    let tr = sim::netloop::simulate(&cfg, a.ticks)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("create {}", a.out.display()))?;
    recorder::write_rows(&a.out.join("user1.csv"), &tr.user1, cfg.axes)?;
    recorder::write_rows(&a.out.join("user2.csv"), &tr.user2, cfg.axes)?;
    recorder::write_rows(&a.out.join("server.csv"), &tr.server, cfg.axes)?;
    println!(
        "wrote {} ticks to {}/{{user1,user2,server}}.csv",
        a.ticks,
        a.out.display()
    );
    Ok(std::process::ExitCode::SUCCESS)
}
