//! Subcommand definitions and dispatch.

pub mod bench;
pub mod check;
pub mod child_server;
pub mod children;
pub mod delay_args;
pub mod design;
pub mod device_limit_args;
pub mod export;
pub mod force_path_args;
pub mod jitter_args;
pub mod live;
pub mod loadgen;
pub mod loop_args;
pub mod margin;
pub mod net_cmds;
pub mod netem;
pub mod netem_delay;
pub mod predict;
pub mod profile_args;
pub mod replay_plant;
pub mod report;
pub mod reproduce;
pub mod run;
pub mod run_exit;
pub mod run_files;
pub mod run_plot;
pub mod run_proxy;
pub mod scheme_args;
pub mod secret;
pub mod session_args;
pub mod simulate;
pub mod sweep;
pub mod wave_drift_line;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// hapticnet: two users touch one shared virtual object over a network, with a
/// stability prediction before and a check after every run.
#[derive(Debug, Parser)]
#[command(name = "hapticnet", version, about)]
pub struct Cli {
    /// More log output (-v info, -vv debug). RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    #[command(subcommand)]
    pub cmd: Cmd,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Cmd {
    /// Predict stability (Jury test and roots) of a loop configuration.
    Predict(predict::PredictArgs),
    /// Simulate the loop offline and write the trajectory as CSV.
    Simulate(simulate::SimulateArgs),
    /// Run the shared-VE server.
    Server(net_cmds::ServerArgs),
    /// Run one user's client.
    Client(net_cmds::ClientArgs),
    /// Replay a recorded run and compare it with the prediction.
    Check(check::CheckArgs),
    /// The main job: server + two clients on localhost, record, check.
    Run(run::RunArgs),
    /// Stability region maps over (Ke, be) with margins, and a recommended coupling.
    Design(design::DesignArgs),
    /// Regenerate every thesis table and the missing figures, ours beside the thesis's.
    Reproduce(reproduce::ReproduceArgs),
    /// Real networked runs over a grid, each checked against its prediction.
    Sweep(sweep::SweepArgs),
    /// A self-contained HTML report of a run or a sweep.
    Report(report::ReportArgs),
    /// UDP proxy impairing each direction with netem syntax (delay, loss, ...).
    Netem(netem::NetemArgs),
    /// Performance figures, each beside a baseline measured in the same run.
    Bench(bench::BenchArgs),
    /// Load generator: N real-time sessions against one server; late %, RTT, server CPU.
    Loadgen(loadgen::LoadgenArgs),
    /// The delay margin of a coupling: largest stable delay, ρ on both sides.
    Margin(margin::MarginArgs),
    /// A recorded run as MCAP (Foxglove, PlotJuggler) or Parquet (pandas, polars).
    Export(export::ExportArgs),
}

/// Sets up `tracing` on stderr.
pub fn init_tracing(verbose: u8) {
    let default = match verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

/// Runs a parsed command line.
pub fn dispatch(cli: Cli) -> Result<std::process::ExitCode> {
    match cli.cmd {
        Cmd::Predict(a) => predict::run(&a),
        Cmd::Simulate(a) => simulate::run(&a),
        Cmd::Server(a) => net_cmds::server(&a),
        Cmd::Client(a) => net_cmds::client(&a),
        Cmd::Check(a) => check::run(&a),
        Cmd::Run(a) => run::run(&a),
        Cmd::Design(a) => design::run(&a),
        Cmd::Reproduce(a) => reproduce::run(&a),
        Cmd::Sweep(a) => sweep::run(&a),
        Cmd::Report(a) => report::run(&a),
        Cmd::Netem(a) => netem::run(&a),
        Cmd::Bench(a) => bench::run(&a),
        Cmd::Loadgen(a) => loadgen::run(&a),
        Cmd::Margin(a) => margin::run(&a),
        Cmd::Export(a) => export::run(&a),
    }
}
