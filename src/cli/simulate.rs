//! `hapticnet simulate`: the offline trajectory as CSV in the recording format.

use super::loop_args::LoopArgs;
use anyhow::{Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};

/// Arguments of `simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub loop_args: LoopArgs,
    /// Number of ticks to simulate.
    #[arg(long, default_value_t = 3000)]
    pub ticks: u64,
    /// Output directory: user1.csv, user2.csv, server.csv are written there.
    #[arg(long, default_value = "out/simulate")]
    pub out: PathBuf,
}

/// Writes rows as CSV with a header.
pub fn write_csv(
    path: &Path,
    header: &[String],
    rows: impl Iterator<Item = Vec<String>>,
) -> Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("create {}", path.display()))?;
    w.write_record(header)?;
    for r in rows {
        w.write_record(&r)?;
    }
    w.flush()?;
    Ok(())
}

/// Runs `simulate`.
pub fn run(a: &SimulateArgs) -> Result<std::process::ExitCode> {
    let cfg = a.loop_args.to_config()?;
    let tr = sim::netloop::simulate(&cfg, a.ticks)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("create {}", a.out.display()))?;
    use sim::netloop::record::{server_header, user_header};
    write_csv(
        &a.out.join("user1.csv"),
        &user_header(),
        tr.user1.iter().map(|r| r.fields()),
    )?;
    write_csv(
        &a.out.join("user2.csv"),
        &user_header(),
        tr.user2.iter().map(|r| r.fields()),
    )?;
    write_csv(
        &a.out.join("server.csv"),
        &server_header(),
        tr.server.iter().map(|r| r.fields()),
    )?;
    println!(
        "wrote {} ticks to {}/{{user1,user2,server}}.csv",
        a.ticks,
        a.out.display()
    );
    Ok(std::process::ExitCode::SUCCESS)
}
