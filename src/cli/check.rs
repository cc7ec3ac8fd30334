//! `hapticnet check RUN_DIR`: replay the recording against the model, compare the
//! observed behaviour with the prediction, write `check.json`.

use anyhow::{Context, Result};
use clap::Args;
use sim::check::{classify, ClassifyInput, Observed};
use sim::netloop::record::{ServerRow, UserRow, FLAG_CLAMPED};
use sim::netloop::LoopConfig;
use sim::plant::Axis;
use sim::predict::predict;
use sim::stability::Verdict;
use std::path::{Path, PathBuf};

/// Arguments of `check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Run directory with manifest.json, user1.csv, user2.csv, server.csv.
    pub run_dir: PathBuf,
    /// Relative tolerance of the replay.
    #[arg(long, default_value_t = 1e-12)]
    pub tolerance: f64,
}

/// The outcome, as written to check.json.
#[derive(Debug, serde::Serialize)]
pub struct CheckOutcome {
    /// Replay comparison.
    pub replay: sim::check::ReplayReport,
    /// Prediction verdict.
    pub predicted: Verdict,
    /// ρ.
    pub max_root_modulus: f64,
    /// Predicted time constant, s.
    pub time_constant_s: f64,
    /// Observation.
    pub observed: sim::check::Classification,
    /// Whether prediction and observation agree (None: undecided).
    pub agree: Option<bool>,
    /// Readable summary.
    pub summary: String,
    /// Plot files written next to the recording.
    pub plots: Vec<PathBuf>,
    /// Per user: how many ticks used a remote velocity `d` ticks old (key: `d`, or
    /// "none" before the first sample), and how many applied a held VE force.
    pub effective_delay: Vec<EffectiveDelay>,
}

/// The delays a user's loop actually ran with.
#[derive(Debug, serde::Serialize)]
pub struct EffectiveDelay {
    /// User 1 or 2.
    pub user: usize,
    /// Ticks by age of the remote velocity used, in ticks (x axis).
    pub xj_age_ticks: std::collections::BTreeMap<String, u64>,
    /// Ticks whose VE force was not that tick's (held).
    pub c_held_ticks: u64,
    /// Ticks in the recording.
    pub ticks: u64,
    /// Ticks whose playout-buffer sample had not arrived (real-time playout).
    pub playout_late_ticks: u64,
}

impl EffectiveDelay {
    fn of(user: usize, rows: &[UserRow]) -> EffectiveDelay {
        let mut ages = std::collections::BTreeMap::new();
        let mut held = 0;
        let mut late = 0;
        for r in rows {
            if r.flags & sim::netloop::record::FLAG_PLAYOUT_LATE != 0 {
                late += 1;
            }
            let key = match r.xj_tick {
                Some(t) => r.tick.saturating_sub(t).to_string(),
                None => "none".to_string(),
            };
            *ages.entry(key).or_insert(0) += 1;
            if r.c_tick != Some(r.tick) {
                held += 1;
            }
        }
        EffectiveDelay {
            user,
            xj_age_ticks: ages,
            c_held_ticks: held,
            ticks: rows.len() as u64,
            playout_late_ticks: late,
        }
    }

    /// The most common remote-velocity age, ticks.
    fn modal_age(&self) -> Option<u64> {
        self.xj_age_ticks
            .iter()
            .filter_map(|(k, v)| k.parse::<u64>().ok().map(|a| (*v, a)))
            .max()
            .map(|(_, a)| a)
    }

    fn line(&self) -> String {
        let ages: Vec<String> = self
            .xj_age_ticks
            .iter()
            .map(|(k, v)| format!("{k}: {v}"))
            .collect();
        format!(
            "user {}: remote velocity age in ticks {{{}}}; VE force held on {} of {} ticks{}",
            self.user,
            ages.join(", "),
            self.c_held_ticks,
            self.ticks,
            if self.playout_late_ticks > 0 {
                format!(
                    "; {} ticks too late for the playout buffer",
                    self.playout_late_ticks
                )
            } else {
                String::new()
            }
        )
    }
}

/// Checks a run directory.
pub fn check_dir(dir: &Path, tolerance: f64) -> Result<CheckOutcome> {
    let man = std::fs::read_to_string(dir.join("manifest.json"))
        .with_context(|| format!("{}: no manifest.json", dir.display()))?;
    let man: serde_json::Value = serde_json::from_str(&man).context("manifest.json is not JSON")?;
    let cfg: LoopConfig =
        serde_json::from_value(man["config"].clone()).context("manifest.json: bad config")?;
    let u1 =
        recorder::read_rows(&dir.join("user1.csv"), UserRow::parse).map_err(anyhow::Error::msg)?;
    let u2 =
        recorder::read_rows(&dir.join("user2.csv"), UserRow::parse).map_err(anyhow::Error::msg)?;
    let sv = recorder::read_rows(&dir.join("server.csv"), ServerRow::parse)
        .map_err(anyhow::Error::msg)?;
    // Runs recorded with the force watchdog name its settings in the manifest.
    let wd = serde_json::from_value(man["watchdog"].clone()).ok();
    let replay = sim::check::check_replay_with_watchdog(&cfg, wd, &u1, &u2, &sv, tolerance)?;
    // With a playout buffer the loop runs at the playout delay D (exactly, when
    // d + Jmax <= D); with hold-last under jitter the nominal d is only a heuristic.
    let pcfg = cfg.prediction_config();
    let jitter_note = match cfg.jitter {
        None => String::new(),
        Some(j) => {
            match j.policy {
                sim::netloop::jitter::JitterPolicy::HoldLast => format!(
                    " (tick jitter up to {} ticks with hold-last: the prediction for the nominal d = {} is a heuristic)",
                    j.dist.max_ticks(),
                    cfg.delays[0]
                ),
                sim::netloop::jitter::JitterPolicy::Playout { delay_ticks } => format!(
                    " (tick jitter up to {} ticks behind a playout buffer: predicted at d = D = {delay_ticks})",
                    j.dist.max_ticks()
                ),
            }
        }
    };
    // A netem run: `run` recorded the force path it predicted with (issue #14).
    let (pcfg, fp_note) = super::netem_delay::apply_recorded(dir, pcfg)?;
    let mut jitter_note = jitter_note;
    if let Some(n) = fp_note {
        jitter_note.push_str(&format!("\n            {n}"));
    }
    let p = predict(&pcfg, Axis::X)?;
    let effective_delay = vec![EffectiveDelay::of(1, &u1), EffectiveDelay::of(2, &u2)];
    if let Some(m) = effective_delay[0].modal_age() {
        if m != pcfg.cross_delays()[0] as u64
            || (!pcfg.has_force_path_delay()
                && effective_delay[0].c_held_ticks * 2 > u1.len() as u64)
        {
            jitter_note.push_str(&format!(
                "\n            note: the run did not run the predicted loop: remote velocity \
                 mostly {m} ticks old (predicted d = {}), VE force held on {} of {} ticks; \
                 the prediction is for the nominal loop",
                pcfg.cross_delays()[0],
                effective_delay[0].c_held_ticks,
                u1.len()
            ));
        }
    }
    let c1: Vec<f64> = u1.iter().map(|r| r.c[0]).collect();
    let clamped: Vec<bool> = u1
        .iter()
        .zip(&u2)
        .map(|(a, b)| (a.flags | b.flags) & FLAG_CLAMPED != 0)
        .collect();
    let observed = classify(ClassifyInput {
        c1: &c1,
        clamped: &clamped,
        period_s: cfg.period_s,
        steady_state_n: p.c1_steady_state,
        dominant_freq_rad_s: p.dominant_pole.freq_rad_s,
        predicted_time_constant_s: p.dominant_pole.time_constant_s,
    });
    let agree = match (p.verdict, observed.observed) {
        (_, Observed::Undecided) => None,
        (Verdict::Stable, Observed::Converging) => Some(true),
        (Verdict::Unstable, Observed::Diverging) => Some(true),
        (Verdict::Marginal, _) => None,
        _ => Some(false),
    };
    let summary = format!(
        "delays: {}\n        {}\n\
         replay: {} ({} ticks, {} of {} values differ, max rel error {:.2e}{})\n\
         prediction: {} (rho = {:.8}, time constant {:.3} s){}\n\
         observed: {} ({})\n\
         agreement: {}",
        effective_delay[0].line(),
        effective_delay[1].line(),
        if replay.holds { "holds" } else { "FAILS" },
        replay.ticks,
        replay.values_differing,
        replay.values_compared,
        replay.max_rel_error,
        if replay.worst.is_empty() {
            String::new()
        } else {
            format!(", worst at {}", replay.worst)
        },
        p.verdict,
        p.max_root_modulus,
        p.dominant_pole.time_constant_s,
        jitter_note,
        observed.observed,
        observed.note,
        match agree {
            Some(true) => "prediction and observation agree".to_string(),
            Some(false) => "prediction and observation DISAGREE".to_string(),
            None => "undecided".to_string(),
        }
    );
    let title = format!(
        "{} run: k = {} N/m, Ke = {} N/m, be = {} N·s/m, d = {}; predicted {}, observed {}",
        if u1.iter().any(|r| r.late_us != 0.0) {
            "real-time"
        } else {
            "lockstep"
        },
        cfg.ve.k,
        cfg.couplings[0].ke,
        cfg.couplings[0].be,
        cfg.delays[0],
        p.verdict,
        observed.observed
    );
    let plots = super::run_plot::write(dir, &u1, &u2, 0, p.c1_steady_state, &title)?;
    Ok(CheckOutcome {
        effective_delay,
        plots,
        replay,
        predicted: p.verdict,
        max_root_modulus: p.max_root_modulus,
        time_constant_s: p.dominant_pole.time_constant_s,
        observed,
        agree,
        summary,
    })
}

/// Runs `check`; exit code 1 when the replay fails or the verdicts disagree.
pub fn run(a: &CheckArgs) -> Result<std::process::ExitCode> {
    let o = check_dir(&a.run_dir, a.tolerance)?;
    println!("{}", o.summary);
    for p in &o.plots {
        println!("plot: {}", p.display());
    }
    std::fs::write(
        a.run_dir.join("check.json"),
        serde_json::to_string_pretty(&o)?,
    )?;
    Ok(if o.replay.holds && o.agree != Some(false) {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::from(1)
    })
}
