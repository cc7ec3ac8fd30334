//! `hapticnet sweep`: real networked runs over a grid, each checked against its
//! prediction; a table, a confusion matrix and maps with the predicted boundary.

mod axes;
mod boundary;
pub mod compare;
mod external;
mod grid;
mod maps;
mod output;

use anyhow::{Context, Result};
use clap::Args;
use grid::{Axis, RunSpec, SweepFile};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Arguments of `sweep` (flags override the TOML file). A sweep's defaults differ
/// from the other commands' on purpose: it studies the thesis's stability boundary,
/// so an axis not given takes the thesis preset's value (lockstep, T = 0.01 s,
/// k = 10 N/m, Ke = 1 N/m, be = 17 N·s/m, d = 1; T = 1 ms in real time), from
/// `loop_args::defaults`. With `--server` none of these applies: the running
/// server's config is every run's.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// A TOML file with the grid (keys as the flags; axes as lists or
    /// `{ from, to, step }`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The flagship experiment: k = 30, Ke = 1, be = 11.6..15.6 step 0.2, d = 1, 2, 3,
    /// lockstep, T = 0.01 s.
    #[arg(long)]
    pub flagship: bool,
    /// lockstep or realtime [default: lockstep].
    #[arg(long)]
    pub mode: Option<String>,
    /// Period T, s [default: 0.01 in lockstep (the thesis preset), 0.001 in real time].
    #[arg(long)]
    pub period: Option<f64>,
    /// VE spring values: `A,B` or `FROM:TO:STEP`, N/m [default: 10].
    #[arg(long)]
    pub k: Option<String>,
    /// VE damper values, N·s/m.
    #[arg(long)]
    pub b: Option<String>,
    /// Coupling Ke values, N/m [default: 1, the thesis preset's].
    #[arg(long)]
    pub ke: Option<String>,
    /// Coupling be values, N·s/m [default: 17, the thesis preset's].
    #[arg(long)]
    pub be: Option<String>,
    /// Delays d, ticks.
    #[arg(long)]
    pub delay: Option<String>,
    /// Simulated length of each run, s, or `auto` (what the classification needs:
    /// 10 predicted time constants, at least 16 dominant periods and 400 ticks after
    /// the human forces settle; at most 600 s in lockstep, 2..20 s in real time).
    #[arg(long)]
    pub duration: Option<String>,
    /// Tick-domain jitter specs, `;`-separated (`none` for none).
    #[arg(long)]
    pub tick_jitter: Option<String>,
    /// Playout delay D for jittered runs, ticks.
    #[arg(long)]
    pub playout: Option<u32>,
    /// netem specs for the uplinks, `;`-separated.
    #[arg(long)]
    pub netem_up: Option<String>,
    /// netem specs for the downlinks, `;`-separated.
    #[arg(long)]
    pub netem_down: Option<String>,
    /// Plants, `;`-separated (an axis; default thesis-x).
    #[arg(long)]
    pub plant: Option<String>,
    /// Human force profiles, `;`-separated, each `P1/P2` (user 1's and user 2's, e.g.
    /// `step:1@300/step:-1@300`; an axis; default `run`'s step:1/step:-1).
    #[arg(long)]
    pub profile: Option<String>,
    /// Repeats of every cell (each with its own impairment seeds unless `--seed`
    /// fixes them); the summary gives each cell's fraction converged.
    #[arg(long)]
    pub repeat: Option<u32>,
    /// Impairment seeds (netem and tick jitter), `A,B` or `FROM:TO:STEP`: an axis.
    #[arg(long)]
    pub seed: Option<String>,
    /// Runs at once (default 2 in lockstep; 1 in real time, where parallel runs share
    /// this machine's two cores with each other's 1 kHz loops).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// `all`: every run keeps its recording; `summary`: a run that agrees keeps only
    /// manifest.json, check.json and session.json (a run that does not agree keeps
    /// everything). Default: all up to 20 runs, summary above.
    #[arg(long)]
    pub keep: Option<String>,
    /// Force-path delays of every run (lockstep: the server's delay lines, as `run
    /// --uplink-ticks/--downlink-ticks`; each run's prediction includes them).
    #[command(flatten)]
    pub force_path: crate::cli::force_path_args::ForcePathArgs,
    /// Run every cell against this running server instead of spawning one per run.
    /// Its config is fixed for the whole sweep (loop, plant, profiles, mode, length,
    /// tick jitter: what the clients get in its Welcome, recorded in each run's
    /// manifest); only client-side axes vary: --repeat, --seed, --netem-up,
    /// --netem-down (in real time the netem delay enters the loop). A grid that sets
    /// anything else is refused before the first run. Needs --server-out.
    #[arg(long, requires = "server_out")]
    pub server: Option<std::net::SocketAddr>,
    /// With --server: that server's --out directory (each run copies its session's
    /// server.csv from there, so every run is checked).
    #[arg(long, requires = "server")]
    pub server_out: Option<PathBuf>,
    /// Carry every run's netem specs on standalone `hapticnet netem` proxies, one per
    /// client (`run --via-proxy`), instead of inside the clients.
    #[arg(long)]
    pub via_proxy: bool,
    /// Compare cross-path schemes on the same grid: `raw,wave,tdpa` (any of them, an
    /// axis). Every run also gets its transparency (felt impedance, force-tracking
    /// error; `docs/schemes.md`, "Comparison"), in compare.csv and summary.json.
    /// Without --ke/--be the coupling is `run`'s design (T = 1 ms unless --period),
    /// and without --profile user 1 pushes 1 N against a passive user 2.
    #[arg(long)]
    pub compare: Option<String>,
    /// Wave impedance b of the wave runs, N·s/m [default: each cell's be, impedance
    /// matching; 33 if be is 0].
    #[arg(long, allow_negative_numbers = true)]
    pub wave_b: Option<f64>,
    /// Upper bound of the TDPA damper α of the tdpa runs, N·s/m [default: 1e4].
    #[arg(long, allow_negative_numbers = true)]
    pub tdpa_alpha_max: Option<f64>,
    /// The tdpa runs' controller: bounded (rate-bounded, the default) or instant.
    #[arg(long)]
    pub tdpa_controller: Option<String>,
    /// Output directory.
    #[arg(long, default_value = "sweeps/latest")]
    pub out: PathBuf,
}

/// What one finished run gave.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunResult {
    /// The run.
    pub spec: RunSpec,
    /// Predicted verdict.
    pub predicted: String,
    /// Predicted ρ.
    pub rho: f64,
    /// converging / diverging / undecided / failed.
    pub observed: String,
    /// Whether prediction and observation agree (None: undecided or failed).
    pub agree: Option<bool>,
    /// Whether the replay held.
    pub replay_holds: bool,
    /// Run directory, relative to the sweep's.
    pub dir: String,
    /// Why a run failed, if it did.
    pub error: Option<String>,
    /// Whether the run was complete (None: no check).
    pub complete: Option<bool>,
    /// The check's outcome (`agree`, `disagree`, `undecided`, `incomplete`,
    /// `replay_fails`) or `failed`.
    pub status: String,
    /// `run`'s exit code (None: killed by a signal or not started).
    pub exit_code: Option<i32>,
    /// Predicted time constant, s (the check's).
    pub tau_predicted_s: Option<f64>,
    /// Observed per-tick rate of the check's deciding fit (None: no fit).
    pub observed_rho: Option<f64>,
    /// Per user: mean age of the remote velocity used, ticks (the effective delay).
    pub delay_mean_ticks: [Option<f64>; 2],
    /// Per user: fraction of ticks with a held VE force.
    pub held_fraction: [Option<f64>; 2],
    /// The larger of the two users' deadline-miss rates (0 in lockstep).
    pub miss_rate: Option<f64>,
    /// Whether the run directory keeps its recording (`--keep`).
    pub recording_kept: bool,
    /// Its transparency (`--compare` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transparency: Option<compare::Transparency>,
}

impl RunResult {
    /// A run of `spec` that has not produced anything yet (status `failed`, nothing
    /// observed), recorded under `dir`: what a run is until its check fills it in.
    pub fn failed(spec: RunSpec, predicted: String, rho: f64, dir: String) -> RunResult {
        RunResult {
            spec,
            predicted,
            rho,
            observed: "failed".into(),
            agree: None,
            replay_holds: false,
            dir,
            error: None,
            complete: None,
            status: "failed".into(),
            exit_code: None,
            tau_predicted_s: None,
            observed_rho: None,
            delay_mean_ticks: [None, None],
            held_fraction: [None, None],
            miss_rate: None,
            recording_kept: true,
            transparency: None,
        }
    }
}

/// Above this many runs a sweep keeps only the summary of the runs that agree,
/// unless `--keep all`.
pub const KEEP_ALL_MAX_RUNS: usize = 20;

/// What `--keep summary` removes from a run that agreed: the recordings, the
/// server's copy, the plots and the netem logs (kept: manifest.json, check.json,
/// session.json, force_path.json).
const HEAVY: [&str; 9] = [
    "user1.csv",
    "user2.csv",
    "server.csv",
    "server",
    "plot.png",
    "plot.svg",
    "netem-user1.log",
    "netem-user2.log",
    "report.html",
];

/// Whether a sweep of `n` runs keeps only summaries (`--keep`, else by size).
fn keep_summary(keep: Option<&str>, n: usize) -> Result<bool> {
    match keep {
        None => Ok(n > KEEP_ALL_MAX_RUNS),
        Some("all") => Ok(false),
        Some("summary") => Ok(true),
        Some(o) => anyhow::bail!("--keep: expected all or summary, got '{o}'"),
    }
}

/// Removes a run's heavy files (see [`HEAVY`]).
fn drop_recording(dir: &Path) {
    for f in HEAVY {
        let p = dir.join(f);
        let _ = if p.is_dir() {
            std::fs::remove_dir_all(&p)
        } else {
            std::fs::remove_file(&p)
        };
    }
}

/// The effective-delay and deadline-miss figures of a check.json, per user.
fn delay_stats(c: &serde_json::Value) -> ([Option<f64>; 2], [Option<f64>; 2], Option<f64>) {
    let mut mean = [None, None];
    let mut held = [None, None];
    if let Some(e) = c["effective_delay"].as_array() {
        for (u, e) in e.iter().take(2).enumerate() {
            let (mut sum, mut n) = (0.0, 0.0);
            if let Some(m) = e["xj_age_ticks"].as_object() {
                for (k, v) in m {
                    if let (Ok(a), Some(v)) = (k.parse::<f64>(), v.as_f64()) {
                        sum += a * v;
                        n += v;
                    }
                }
            }
            mean[u] = (n > 0.0).then(|| sum / n);
            held[u] = match (e["c_held_ticks"].as_f64(), e["ticks"].as_f64()) {
                (Some(h), Some(t)) if t > 0.0 => Some(h / t),
                _ => None,
            };
        }
    }
    let miss = c["deadline_misses"].as_array().map(|m| {
        m.iter()
            .filter_map(|u| u["rate"].as_f64())
            .fold(0.0, f64::max)
    });
    (mean, held, miss)
}

fn flagship() -> SweepFile {
    SweepFile {
        mode: Some("lockstep".into()),
        period: Some(0.01),
        k: Some(Axis::List(vec![30.0])),
        ke: Some(Axis::List(vec![1.0])),
        be: Some(Axis::Range {
            from: 11.6,
            to: 15.6,
            step: 0.2,
        }),
        delay: Some(Axis::List(vec![1.0, 2.0, 3.0])),
        ..SweepFile::default()
    }
}

fn merged(a: &SweepArgs) -> Result<SweepFile> {
    let mut f = if a.flagship {
        flagship()
    } else {
        SweepFile::default()
    };
    if let Some(p) = &a.config {
        let text = std::fs::read_to_string(p).with_context(|| format!("read {}", p.display()))?;
        f = toml::from_str(&text).with_context(|| format!("{}: not a sweep file", p.display()))?;
    }
    let axis = |s: &Option<String>| s.as_deref().map(Axis::parse).transpose();
    let list = |s: &Option<String>| {
        s.as_ref()
            .map(|s| s.split(';').map(|x| x.trim().to_string()).collect())
    };
    if a.mode.is_some() {
        f.mode = a.mode.clone();
    }
    if a.period.is_some() {
        f.period = a.period;
    }
    for (slot, v) in [
        (&mut f.k, axis(&a.k)?),
        (&mut f.b, axis(&a.b)?),
        (&mut f.ke, axis(&a.ke)?),
        (&mut f.be, axis(&a.be)?),
        (&mut f.delay, axis(&a.delay)?),
        (&mut f.seed, axis(&a.seed)?),
    ] {
        if v.is_some() {
            *slot = v;
        }
    }
    if let Some(d) = &a.duration {
        f.duration = Some(match d.parse::<f64>() {
            Ok(x) => toml::Value::Float(x),
            Err(_) => toml::Value::String(d.clone()),
        });
    }
    if a.tick_jitter.is_some() {
        f.tick_jitter = list(&a.tick_jitter);
    }
    if a.playout.is_some() {
        f.playout = a.playout;
    }
    if a.netem_up.is_some() {
        f.netem_up = list(&a.netem_up);
    }
    if a.netem_down.is_some() {
        f.netem_down = list(&a.netem_down);
    }
    if a.jobs.is_some() {
        f.jobs = a.jobs;
    }
    if let Some(p) = list(&a.plant) {
        f.plant = Some(grid::StrList::Many(p));
    }
    if a.profile.is_some() {
        f.profile = list(&a.profile);
    }
    if a.repeat.is_some() {
        f.repeat = a.repeat;
    }
    if a.keep.is_some() {
        f.keep = a.keep.clone();
    }
    if a.force_path.uplink_ticks.is_some() {
        f.uplink_ticks = a.force_path.uplink_ticks;
    }
    if a.force_path.downlink_ticks.is_some() {
        f.downlink_ticks = a.force_path.downlink_ticks;
    }
    if let Some(c) = &a.compare {
        f.compare = Some(c.split(',').map(|x| x.trim().to_string()).collect());
    }
    if a.wave_b.is_some() {
        f.wave_b = a.wave_b;
    }
    if a.tdpa_alpha_max.is_some() {
        f.tdpa_alpha_max = a.tdpa_alpha_max;
    }
    if a.tdpa_controller.is_some() {
        f.tdpa_controller = a.tdpa_controller.clone();
    }
    if f.compare.is_some() && a.server.is_none() {
        compare_defaults(&mut f)?;
    }
    Ok(f)
}

/// A comparison's defaults where the grid leaves them: `run`'s loop (T = 1 ms, the
/// coupling `run` designs for it, as the `design:` line prints; the schemes'
/// defaults, wave b = 33 N·s/m, are matched to it), and user 1 pushing 1 N against
/// a passive user 2 (with antisymmetric pushes every symmetric scheme keeps
/// f_2 = −f_1, and the force-tracking error would say nothing).
fn compare_defaults(f: &mut SweepFile) -> Result<()> {
    // A bad scheme list is refused before the design runs.
    grid::schemes(f)?;
    if f.period.is_none() && f.mode.as_deref() != Some("realtime") {
        f.period = Some(crate::cli::loop_args::defaults::PERIOD_S);
    }
    if f.ke.is_none() && f.be.is_none() {
        let first = |a: &Option<Axis>, d: f64| -> Result<f64> {
            Ok(match a {
                Some(a) => a.values()?.first().copied().unwrap_or(d),
                None => d,
            })
        };
        use crate::cli::loop_args::defaults as dflt;
        let p = crate::cli::loop_args::LoopParams {
            k: first(&f.k, dflt::K_N_PER_M)?,
            b: first(&f.b, dflt::B_NS_PER_M)?,
            ke: 0.0,
            be: 0.0,
            delay: 1,
            delay2: None,
            ks: dflt::KS,
            period: f.period.unwrap_or(dflt::PERIOD_S),
            plant: f
                .plant
                .as_ref()
                .and_then(|p| p.values().first().cloned())
                .unwrap_or_else(|| dflt::PLANT.to_string()),
            axes: dflt::AXES.to_string(),
            coupling_source: crate::cli::loop_args::CouplingSource::Given,
            scheme: sim::netloop::scheme::Scheme::Raw,
        };
        let (ke, be, note) = crate::cli::loop_args::design_coupling(&p)?;
        println!("{note} (the coupling of every run: --ke/--be not given)");
        f.ke = Some(Axis::List(vec![ke]));
        f.be = Some(Axis::List(vec![be]));
    }
    if f.profile.is_none() {
        f.profile = Some(vec!["step:1/step:0".to_string()]);
    }
    Ok(())
}

/// How a run's length is chosen.
type DurationRule = Box<dyn Fn(&RunSpec) -> Result<f64> + Sync>;

/// The run length: a number, or `auto` from the predicted time constant.
fn duration_rule(f: &SweepFile) -> Result<DurationRule> {
    match &f.duration {
        Some(toml::Value::Float(x)) => {
            let x = *x;
            anyhow::ensure!(x > 0.0 && x.is_finite(), "duration must be > 0 s");
            Ok(Box::new(move |_| Ok(x)))
        }
        Some(toml::Value::Integer(x)) => {
            let x = *x as f64;
            anyhow::ensure!(x > 0.0, "duration must be > 0 s");
            Ok(Box::new(move |_| Ok(x)))
        }
        None => Ok(Box::new(auto_duration)),
        Some(toml::Value::String(s)) if s == "auto" => Ok(Box::new(auto_duration)),
        Some(v) => anyhow::bail!("duration: a number of seconds or \"auto\", got {v}"),
    }
}

/// `--duration auto`: what the classification needs, from the prediction. After the
/// human forces settle the classifier fits the envelope's second half (from 10 % of
/// the window on) and asks for a 2x change: about 1.5 time constants τ for a growing
/// mode, less for a decaying one (`sim::check::classify`; its "run longer" hint asks
/// for 3τ). The window is 10τ (a margin over both), at least 16 periods of the
/// dominant oscillation (blocks of one period, capped at 1/8 of the window) and 400
/// ticks; at most 600 s in lockstep and 20 s in real time, and at least 2 s in real
/// time (its disturbance floor needs time to show). It used to be 10τ clamped to
/// 60..600 s in lockstep: 60 000 ticks per run at 1 kHz however fast the loop.
fn auto_duration(r: &RunSpec) -> Result<f64> {
    let cfg = r.prediction_config()?;
    let p = sim::predict::predict(&cfg, sim::plant::Axis::X)?;
    let tau = p.dominant_pole.time_constant_s;
    let t = r.period;
    let profiles = [
        crate::cli::loop_args::parse_profile(r.profile1.as_deref().unwrap_or("step:1"))?,
        crate::cli::loop_args::parse_profile(r.profile2.as_deref().unwrap_or("step:-1"))?,
    ];
    let (lo, hi) = if r.mode == "lockstep" {
        (0.0, 600.0)
    } else {
        (2.0, 20.0)
    };
    let Some(settled) = sim::check::classify::input_settled_tick(&profiles) else {
        // A profile that never settles is never decided: the longest run.
        return Ok((hi / t).round() * t);
    };
    let osc = if p.dominant_pole.freq_rad_s > 0.0 {
        2.0 * std::f64::consts::PI / p.dominant_pole.freq_rad_s
    } else {
        0.0
    };
    let window = if tau.is_finite() {
        (10.0 * tau).max(16.0 * osc).max(400.0 * t)
    } else {
        hi
    };
    let d = (settled as f64 * t + window).clamp(lo, hi);
    Ok((d / t).round() * t)
}

/// The prediction of a run's spec (verdict, ρ), or ("error", NaN).
fn prediction_of(r: &RunSpec) -> (String, f64) {
    let cfg = r.prediction_config();
    match cfg.and_then(|c| Ok(sim::predict::predict(&c, sim::plant::Axis::X)?)) {
        Ok(p) => (p.verdict.to_string(), p.max_root_modulus),
        Err(_) => ("error".to_string(), f64::NAN),
    }
}

fn run_one(
    exe: &Path,
    out: &Path,
    r: &RunSpec,
    summary_only: bool,
    target: &external::Target,
    compare: bool,
) -> RunResult {
    let rel = format!("runs/{:04}", r.index);
    let dir = out.join(&rel);
    // An external server's loop is known from the run's manifest, after the run.
    let (predicted, rho) = match target.server {
        None => prediction_of(r),
        Some(_) => ("unknown".to_string(), f64::NAN),
    };
    let mut res = RunResult::failed(r.clone(), predicted, rho, rel);
    let mut cmd = std::process::Command::new(exe);
    // The run dies with the sweep (its own children die with it in turn). Spawned
    // from the worker thread that waits for it, which PR_SET_PDEATHSIG follows.
    crate::cli::children::die_with_parent(&mut cmd);
    let output = cmd
        .arg("run")
        .args(r.flags_for(target))
        .arg("--out")
        .arg(&dir)
        .stdin(std::process::Stdio::null())
        .output();
    match output {
        Err(e) => res.error = Some(format!("spawn: {e}")),
        Ok(o) => {
            if target.server.is_some() {
                // The loop the server hosted, from the Welcome user 1 recorded.
                match external::fill_from_manifest(&mut res.spec, &dir) {
                    Ok(()) => (res.predicted, res.rho) = prediction_of(&res.spec),
                    Err(e) => res.error = Some(format!("{e:#}")),
                }
            }
            // The run directory is fresh (the sweep's is), so a check.json in it is
            // this run's; its outcome must be the one `run` exited with.
            res.exit_code = o.status.code();
            let check = std::fs::read_to_string(dir.join("check.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
            let err = String::from_utf8_lossy(&o.stderr);
            let last = err.lines().last().unwrap_or("").to_string();
            match (o.status.code(), check) {
                // run's safety-stop and peer-timeout codes are the check's incomplete.
                (Some(code @ (0 | 1 | 3 | 4 | 6 | 7)), Some(c))
                    if c["exit_code"].as_i64() == Some(if code >= 6 { 4 } else { code.into() }) =>
                {
                    res.observed = c["observed"]["observed"]
                        .as_str()
                        .unwrap_or("failed")
                        .to_string();
                    res.agree = c["agree"].as_bool();
                    // The prediction `check` held the run against (for a netem run it
                    // includes the force path `run` derived from the netem specs).
                    if let (Some(v), Some(r)) =
                        (c["predicted"].as_str(), c["max_root_modulus"].as_f64())
                    {
                        res.predicted = v.to_string();
                        res.rho = r;
                    }
                    res.replay_holds = c["replay"]["holds"].as_bool().unwrap_or(false);
                    res.tau_predicted_s = c["time_constant_s"].as_f64();
                    res.observed_rho = c["axes"][0]["observed_rho_per_tick"].as_f64();
                    (res.delay_mean_ticks, res.held_fraction, res.miss_rate) = delay_stats(&c);
                    res.complete = c["complete"].as_bool();
                    res.status = match code {
                        6 => "safety_stop".to_string(),
                        7 => "peer_timeout".to_string(),
                        _ => c["status"].as_str().unwrap_or("failed").to_string(),
                    };
                    if res.complete == Some(false) {
                        res.error = Some(format!(
                            "incomplete: {}",
                            c["completeness"]["reasons"]
                                .as_array()
                                .map(|r| r
                                    .iter()
                                    .filter_map(|x| x.as_str())
                                    .collect::<Vec<_>>()
                                    .join("; "))
                                .unwrap_or_default()
                        ));
                    }
                }
                (Some(code), _) if code == i32::from(crate::cli::run_exit::REFUSED) => {
                    res.status = "refused".into();
                    res.error = Some(format!("refused: {last}"));
                }
                (code, c) => {
                    res.error = Some(format!(
                        "run exited with {}{}: {last}",
                        o.status,
                        match (code, c) {
                            (Some(_), Some(_)) => " (its check.json says otherwise)",
                            _ => "",
                        }
                    ));
                }
            }
        }
    }
    // Measured before --keep summary drops the recording.
    if compare && res.status != "failed" && res.status != "refused" {
        match compare::measure(&dir, &res.observed) {
            Ok(t) => res.transparency = Some(t),
            Err(e) => {
                let note = format!("transparency not measured: {e:#}");
                res.error = Some(match res.error.take() {
                    Some(e) => format!("{e}; {note}"),
                    None => note,
                });
            }
        }
    }
    if summary_only && res.status == "agree" {
        drop_recording(&dir);
        res.recording_kept = false;
    }
    res
}

/// Runs `sweep`.
pub fn run(a: &SweepArgs) -> Result<std::process::ExitCode> {
    let f = merged(a)?;
    let target = external::Target {
        server: a.server.map(|addr| external::External {
            addr,
            out: a.server_out.clone().unwrap_or_default(),
        }),
        via_proxy: a.via_proxy,
    };
    let refused = |e: anyhow::Error| {
        eprintln!("refused: {e:#}; nothing was run");
        Ok(std::process::ExitCode::from(crate::cli::run_exit::REFUSED))
    };
    if let Some(ext) = &target.server {
        if let Err(e) = external::refuse_server_side(&f, a.flagship, ext) {
            return refused(e);
        }
    }
    // Against an external server its session length applies (known from the
    // manifest after each run).
    let rule: DurationRule = match target.server {
        Some(_) => Box::new(|_| Ok(0.0)),
        None => duration_rule(&f)?,
    };
    // Every run is validated before the first one starts (a typo in the last netem
    // spec used to surface only when its run started); a refused grid exits REFUSED.
    let mut runs =
        match grid::expand(&f, &*rule).and_then(|r| grid::validate_all(&r, &target).map(|_| r)) {
            Ok(r) => r,
            Err(e) => return refused(e),
        };
    if target.server.is_some() {
        runs.iter_mut().for_each(external::mark_unknown);
    }
    let summary_only = keep_summary(f.keep.as_deref(), runs.len())?;
    let comparing = f.compare.is_some();
    // An external server's mode is not known before its first Welcome: one at a
    // time unless --jobs says otherwise.
    let realtime = target.server.is_some() || runs.iter().any(|r| r.mode == "realtime");
    let jobs = f.jobs.unwrap_or(if realtime { 1 } else { 2 }).clamp(1, 16);
    if realtime && jobs > 1 {
        eprintln!(
            "warning: {jobs} real-time runs at once share this machine's cores: their 1 kHz \
             loops miss deadlines they would not miss alone, so repeats are not comparable \
             (see each run's deadline-miss rate in sweep.csv); --jobs 1 runs them one at a time"
        );
    }
    // Stale files must not become results: a fresh directory, or an empty one.
    if let Ok(mut entries) = std::fs::read_dir(&a.out) {
        anyhow::ensure!(
            entries.next().is_none(),
            "{} is not empty (an earlier sweep?); choose a fresh --out directory",
            a.out.display()
        );
    }
    std::fs::create_dir_all(a.out.join("runs"))
        .with_context(|| format!("create {}", a.out.display()))?;
    std::fs::write(
        a.out.join("sweep.json"),
        serde_json::to_string_pretty(&runs)?,
    )?;
    let exe = std::env::current_exe().context("locate own binary")?;
    if let Some(ext) = &target.server {
        println!(
            "sweep: against the running server at {} (its config in every run; records in {})",
            ext.addr,
            ext.out.display()
        );
    }
    println!(
        "sweep: {} runs, {} at a time, recording to {}{}{}",
        runs.len(),
        jobs,
        a.out.display(),
        if a.via_proxy {
            " (netem on standalone proxies)"
        } else {
            ""
        },
        if summary_only {
            " (--keep summary: runs that agree keep manifest.json, check.json, session.json only)"
        } else {
            ""
        }
    );
    let bar = indicatif::ProgressBar::new(runs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} run {pos}/{len} [{bar:40}] {percent}% elapsed {elapsed} eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let queue = Mutex::new(
        runs.iter()
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect::<Vec<_>>(),
    );
    let results = Mutex::new(Vec::with_capacity(runs.len()));
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let next = queue.lock().map(|mut q| q.pop()).unwrap_or(None);
                let Some(r) = next else { break };
                let res = run_one(&exe, &a.out, r, summary_only, &target, comparing);
                bar.inc(1);
                if let Ok(mut v) = results.lock() {
                    v.push(res);
                }
            });
        }
    });
    bar.finish_and_clear();
    let mut results = results.into_inner().unwrap_or_default();
    results.sort_by_key(|r| r.spec.index);
    if comparing {
        compare::fill_references(&mut results);
    }
    if target.server.is_some() {
        fill_unrecorded(&mut results);
        // sweep.json was written with the server's config unknown.
        let specs: Vec<&RunSpec> = results.iter().map(|r| &r.spec).collect();
        std::fs::write(
            a.out.join("sweep.json"),
            serde_json::to_string_pretty(&specs)?,
        )?;
    }
    output::write_all(&a.out, &results)?;
    let code = exit_code(&results);
    if code != 0 {
        println!("exit {code}: {}", exit_meaning(code));
    }
    Ok(std::process::ExitCode::from(code))
}

/// Against an external server: a run that recorded no manifest (it failed before
/// the Welcome) gets the server-side fields of the first run that did (one server,
/// one config), and says so.
fn fill_unrecorded(results: &mut [RunResult]) {
    let Some(known) = results
        .iter()
        .find(|r| r.spec.mode != external::UNKNOWN)
        .map(|r| r.spec.clone())
    else {
        return;
    };
    for r in results
        .iter_mut()
        .filter(|r| r.spec.mode == external::UNKNOWN)
    {
        external::copy_server_side(&known, &mut r.spec);
        let note = format!(
            "the server's config from run {:04}'s manifest (this run recorded none)",
            known.index
        );
        r.error = Some(match r.error.take() {
            Some(e) => format!("{e}; {note}"),
            None => note,
        });
    }
}

/// The sweep's exit code: 0 when every run agreed; otherwise the most serious
/// outcome of any run, in this order: 5 a run failed (its process, or no outcome),
/// 1 a replay failed or a run disagreed, 8 a run's config was refused, 6 a safety
/// stop, 7 a peer timeout, 4 another incomplete run, 3 an undecided run.
pub fn exit_code(rs: &[RunResult]) -> u8 {
    use crate::cli::run_exit::{PEER_TIMEOUT, REFUSED, SAFETY_STOP};
    let has = |s: &str| rs.iter().any(|r| r.status == s);
    if has("failed") {
        5
    } else if has("replay_fails") || has("disagree") {
        1
    } else if has("refused") {
        REFUSED
    } else if has("safety_stop") {
        SAFETY_STOP
    } else if has("peer_timeout") {
        PEER_TIMEOUT
    } else if has("incomplete") {
        4
    } else if has("undecided") {
        3
    } else {
        0
    }
}

fn exit_meaning(code: u8) -> &'static str {
    match code {
        5 => "a run failed (see summary.txt)",
        1 => "a run's replay failed or it disagreed with its prediction",
        8 => "a run's config was refused",
        6 => "a run ended in a safety stop",
        7 => "a run ended in a peer timeout",
        4 => "a run is incomplete",
        3 => "a run is undecided",
        _ => "",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(mode: &str, period: f64, be: f64, profile1: Option<&str>) -> RunSpec {
        RunSpec {
            index: 0,
            mode: mode.into(),
            period,
            plant: "thesis-x".into(),
            duration: 0.0,
            k: 30.0,
            b: 0.0,
            ke: 1.0,
            be,
            delay: 1,
            tick_jitter: None,
            playout: None,
            netem_up: None,
            netem_down: None,
            uplink_ticks: [0, 0],
            downlink_ticks: [0, 0],
            profile1: profile1.map(String::from),
            profile2: None,
            repeat: 0,
            seed: None,
            scheme: sim::netloop::scheme::Scheme::Raw,
        }
    }

    #[test]
    fn auto_duration_follows_the_time_constant_not_a_fixed_floor() {
        let tau = |s: &RunSpec| {
            let c = s.prediction_config().unwrap();
            sim::predict::predict(&c, sim::plant::Axis::X)
                .unwrap()
                .dominant_pole
                .time_constant_s
        };
        // A fast loop (run's design at T = 1 ms, tau = 0.011 s): far below the old
        // 60 s lockstep floor (60 000 ticks), still >= 10 tau and >= 400 ticks.
        let mut fast = spec("lockstep", 0.001, 33.0, None);
        (fast.k, fast.ke) = (10.0, 1300.0);
        let d = auto_duration(&fast).unwrap();
        assert!(
            d < 1.0 && d >= 10.0 * tau(&fast) - 0.001 && d >= 0.4 - 1e-9,
            "{d} s, tau {}",
            tau(&fast)
        );
        // Near the boundary (rho = 0.9993, tau = 14.9 s): 10 tau.
        let slow = spec("lockstep", 0.01, 14.8, None);
        let d = auto_duration(&slow).unwrap();
        assert!((d - 10.0 * tau(&slow)).abs() < 0.02, "{d}");
        // A late input start adds its settling time.
        let late = spec("lockstep", 0.01, 14.8, Some("step:1@3000"));
        assert!(
            (auto_duration(&late).unwrap() - auto_duration(&slow).unwrap() - 30.0).abs() < 0.02
        );
        // A profile that never settles gets the longest run.
        let sine = spec("lockstep", 0.01, 11.6, Some("sine:1,2"));
        assert_eq!(auto_duration(&sine).unwrap(), 600.0);
        // Real time: at least 2 s.
        assert!(auto_duration(&spec("realtime", 0.01, 11.6, None)).unwrap() >= 2.0);
    }

    #[test]
    fn the_sweep_exit_code_is_its_most_serious_run_outcome() {
        let r = |status: &str| RunResult {
            spec: spec("lockstep", 0.01, 12.0, None),
            predicted: "stable".into(),
            rho: 0.9,
            observed: "converging".into(),
            agree: Some(true),
            replay_holds: true,
            dir: String::new(),
            error: None,
            complete: Some(true),
            status: status.into(),
            exit_code: Some(0),
            tau_predicted_s: None,
            observed_rho: None,
            delay_mean_ticks: [None, None],
            held_fraction: [None, None],
            miss_rate: None,
            recording_kept: true,
            transparency: None,
        };
        assert_eq!(exit_code(&[r("agree"), r("agree")]), 0);
        for (s, c) in [
            ("undecided", 3),
            ("incomplete", 4),
            ("peer_timeout", 7),
            ("safety_stop", 6),
            ("refused", 8),
            ("disagree", 1),
            ("replay_fails", 1),
            ("failed", 5),
        ] {
            assert_eq!(exit_code(&[r("agree"), r(s)]), c, "{s}");
        }
        assert_eq!(exit_code(&[r("undecided"), r("safety_stop")]), 6);
        assert_eq!(exit_code(&[r("failed"), r("disagree")]), 5);
    }

    /// Against an external server a run without a manifest takes the config of one
    /// that has one, and says so; with none known, the fields stay unknown.
    #[test]
    fn an_unrecorded_run_takes_the_servers_config_from_a_recorded_one() {
        let res = |s: RunSpec| RunResult::failed(s, "unknown".into(), f64::NAN, String::new());
        let mut unknown = spec("lockstep", 0.01, 12.0, None);
        external::mark_unknown(&mut unknown);
        assert!(unknown.k.is_nan() && unknown.mode == external::UNKNOWN);
        let mut only_unknown = vec![res(unknown.clone())];
        fill_unrecorded(&mut only_unknown);
        assert!(only_unknown[0].spec.k.is_nan() && only_unknown[0].error.is_none());
        let mut known = spec("lockstep", 0.01, 16.0, None);
        known.index = 1;
        let mut rs = vec![res(unknown), res(known)];
        fill_unrecorded(&mut rs);
        assert_eq!((rs[0].spec.k, rs[0].spec.be), (30.0, 16.0));
        assert!(rs[0].error.as_deref().unwrap().contains("run 0001"));
        assert!(rs[1].error.is_none());
    }

    #[test]
    fn keep_defaults_by_size_and_refuses_unknown_values() {
        assert!(!keep_summary(None, KEEP_ALL_MAX_RUNS).unwrap());
        assert!(keep_summary(None, KEEP_ALL_MAX_RUNS + 1).unwrap());
        assert!(!keep_summary(Some("all"), 1000).unwrap());
        assert!(keep_summary(Some("summary"), 1).unwrap());
        assert!(keep_summary(Some("some"), 1).is_err());
    }
}
