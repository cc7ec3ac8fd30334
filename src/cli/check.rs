//! `hapticnet check RUN_DIR`: replay the recording against the model, compare the
//! observed behaviour with the prediction, write `check.json`.

use super::run_files::RunFiles;
use anyhow::{Context, Result};
use clap::Args;
use sim::check::{classify, CheckStatus, ClassifyInput, Completeness, ServerEnd};
use sim::netloop::record::{
    AxisSet, RecordRow, ServerRow, UserRow, FLAG_CLAMPED, FLAG_SAFETY_STOP,
};
use sim::netloop::scheme::wave_drift::WaveCorrection;
use sim::netloop::LoopConfig;
use sim::plant::Axis;
use sim::predict::predict;
use sim::stability::Verdict;
use std::path::{Path, PathBuf};

/// Arguments of `check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Run directory with manifest.json, user1.csv, user2.csv, server.csv and
    /// session.json; or, for a session started by hand, the directories that hold
    /// them (each client's --out and the server's session-N), read as they are. Each
    /// file must be in exactly one; check.json and the plots go to the first.
    #[arg(required = true, num_args = 1..)]
    pub run_dirs: Vec<PathBuf>,
    /// Relative tolerance of the replay.
    #[arg(long, default_value_t = 1e-12)]
    pub tolerance: f64,
}

/// The outcome, as written to check.json.
#[derive(Debug, serde::Serialize)]
pub struct CheckOutcome {
    /// Whether the run recorded its planned length and ended normally.
    pub complete: bool,
    /// The completeness verdict with its reasons.
    pub completeness: Completeness,
    /// The outcome (agree, replay fails, disagree, undecided, incomplete).
    pub status: CheckStatus,
    /// The exit code of `check` for this outcome.
    pub exit_code: u8,
    /// Per active axis: prediction and observation.
    pub axes: Vec<AxisOutcome>,
    /// Replay comparison.
    pub replay: sim::check::ReplayReport,
    /// Prediction verdict (first active axis).
    pub predicted: Verdict,
    /// ρ (first active axis).
    pub max_root_modulus: f64,
    /// Predicted time constant, s.
    pub time_constant_s: f64,
    /// Observation (first active axis; every axis in `axes`).
    pub observed: sim::check::Classification,
    /// Whether prediction and observation agree on every active axis (None:
    /// undecided).
    pub agree: Option<bool>,
    /// Readable summary.
    pub summary: String,
    /// Plot files written next to the recording.
    pub plots: Vec<PathBuf>,
    /// Per user: how many ticks used a remote velocity `d` ticks old (key: `d`, or
    /// "none" before the first sample), and how many applied a held VE force.
    pub effective_delay: Vec<EffectiveDelay>,
    /// Per user: ticks that started more than half a period after their deadline
    /// (the pacer's miss rule); all zero in lockstep, which has no deadlines.
    pub deadline_misses: Vec<DeadlineMisses>,
}

/// Above this fraction of missed deadlines (either user) `check` warns that the
/// real-time loop did not keep its schedule: 1 %.
pub const MISS_WARN_FRACTION: f64 = 0.01;

/// One user's missed deadlines.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DeadlineMisses {
    /// User 1 or 2.
    pub user: usize,
    /// Ticks whose start was later than `threshold_us` after its deadline.
    pub missed_ticks: u64,
    /// Ticks in the recording.
    pub ticks: u64,
    /// `missed_ticks / ticks` (0 without ticks).
    pub rate: f64,
    /// The miss threshold, µs: half a period, as the pacer counts a miss.
    pub threshold_us: f64,
}

impl DeadlineMisses {
    /// Counts the misses of one user's rows at period `period_s`.
    pub fn of(user: usize, rows: &[UserRow], period_s: f64) -> DeadlineMisses {
        let threshold_us = period_s * 1e6 / 2.0;
        let missed_ticks = rows.iter().filter(|r| r.late_us > threshold_us).count() as u64;
        let ticks = rows.len() as u64;
        DeadlineMisses {
            user,
            missed_ticks,
            ticks,
            rate: if ticks == 0 {
                0.0
            } else {
                missed_ticks as f64 / ticks as f64
            },
            threshold_us,
        }
    }
}

/// The deadline-miss line of the summary, with the warning above
/// [`MISS_WARN_FRACTION`].
fn misses_line(m: &[DeadlineMisses]) -> String {
    let per: Vec<String> = m
        .iter()
        .map(|u| {
            format!(
                "user {} {} of {} ({:.2} %)",
                u.user,
                u.missed_ticks,
                u.ticks,
                100.0 * u.rate
            )
        })
        .collect();
    let worst = m.iter().map(|u| u.rate).fold(0.0, f64::max);
    format!(
        "deadline misses (tick started > {:.0} µs, half a period, after its deadline): {}{}",
        m.first().map_or(0.0, |u| u.threshold_us),
        per.join(", "),
        if worst > MISS_WARN_FRACTION {
            format!(
                "\n        WARNING: more than {:.0} % of ticks missed their deadline: the \
                 real-time loop did not keep its schedule, so this run and a repeat of it \
                 may differ (run fewer processes at once, or use lockstep)",
                100.0 * MISS_WARN_FRACTION
            )
        } else {
            String::new()
        }
    )
}

/// The age of the remote velocity a tick used: ticks, or none before the first
/// sample. Sorted numerically (0, 1, 2, 10, then none); written as a string key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum AgeKey {
    /// This many ticks old.
    Ticks(u64),
    /// No sample yet.
    None,
}

impl std::fmt::Display for AgeKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AgeKey::Ticks(t) => write!(f, "{t}"),
            AgeKey::None => write!(f, "none"),
        }
    }
}

impl serde::Serialize for AgeKey {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// One axis: what was predicted and what was observed.
#[derive(Debug, serde::Serialize)]
pub struct AxisOutcome {
    /// `x`, `y` or `z`.
    pub axis: String,
    /// Predicted verdict at the effective delay.
    pub predicted: Verdict,
    /// ρ, per tick.
    pub max_root_modulus: f64,
    /// Predicted time constant, s.
    pub time_constant_s: f64,
    /// The observed class with its evidence.
    pub observed: sim::check::Classification,
    /// The realized rate of the loop that ran (None with the reason in
    /// `realized_error`).
    pub realized: Option<sim::check::RealizedRate>,
    /// Why no realized rate could be computed.
    pub realized_error: Option<String>,
    /// Observed per-tick rate `exp(λ·T)` of the deciding fit (None if no fit).
    pub observed_rho_per_tick: Option<f64>,
    /// The observed rate held against the exact realized one, with its tolerance
    /// (None: no fit, the realized rate is an estimate or marginal, or the force
    /// saturated in the window: see `rate_saturated_at_tick`).
    pub rate_check: Option<sim::check::RateCheck>,
    /// The first tick at which the force saturated (was clamped) inside the window
    /// the class is decided on: the fits stop there, so the rate of a fit cut short is
    /// not held against the realized one (`sim::check::saturated_in_window`).
    pub rate_saturated_at_tick: Option<u64>,
    /// When the deciding fit spans less than half a period of the realized dominant
    /// mode: that half period, s. The rate of so short a fit is not held against the
    /// realized one (`sim::check::min_rate_span_s`).
    #[serde(default)]
    pub rate_span_needed_s: Option<f64>,
    /// This axis's agreement (None: undecided).
    pub agree: Option<bool>,
}

/// The delays a user's loop actually ran with.
#[derive(Debug, serde::Serialize)]
pub struct EffectiveDelay {
    /// User 1 or 2.
    pub user: usize,
    /// Ticks by age of the remote velocity used, in ticks (x axis).
    pub xj_age_ticks: std::collections::BTreeMap<AgeKey, u64>,
    /// Ticks whose VE force was held: the tick applied the VE force of an earlier
    /// server tick because its own had not arrived (by design with a downlink delay).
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
                Some(t) => AgeKey::Ticks(r.tick.saturating_sub(t)),
                None => AgeKey::None,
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

    /// The mean remote-velocity age over the ticks that had a sample, ticks.
    fn mean_age(&self) -> f64 {
        let (mut sum, mut n) = (0.0, 0u64);
        for (k, v) in &self.xj_age_ticks {
            if let AgeKey::Ticks(a) = k {
                sum += (a * v) as f64;
                n += v;
            }
        }
        if n == 0 {
            f64::NAN
        } else {
            sum / n as f64
        }
    }

    /// The most common remote-velocity age, ticks.
    pub fn modal_age(&self) -> Option<u64> {
        self.xj_age_ticks
            .iter()
            .filter_map(|(k, v)| match k {
                AgeKey::Ticks(a) => Some((*v, *a)),
                AgeKey::None => None,
            })
            .max()
            .map(|(_, a)| a)
    }

    fn line(&self) -> String {
        let ages = self.ages_text();
        format!(
            "user {}: remote velocity age in ticks {{{}}}; VE force held (an earlier tick's \
             force applied, this tick's not yet arrived) on {} of {} ticks{}",
            self.user,
            ages,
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

impl EffectiveDelay {
    /// The age histogram as text: every age when there are at most
    /// [`AGES_SHOWN`], otherwise the [`AGES_SHOWN`] most common ones and a summary of
    /// the rest (an outage gives one tick at each of hundreds of ages; `check.json`
    /// keeps them all).
    fn ages_text(&self) -> String {
        let text = |v: &[(&AgeKey, &u64)]| {
            v.iter()
                .map(|(k, n)| format!("{k}: {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let all: Vec<(&AgeKey, &u64)> = self.xj_age_ticks.iter().collect();
        if all.len() <= AGES_SHOWN {
            return text(&all);
        }
        // The most common ages by count, in age order, then "none" (ticks before the
        // first sample) if any, then the rest as one range.
        let mut ticks: Vec<(&AgeKey, &u64)> = all
            .iter()
            .copied()
            .filter(|(k, _)| matches!(k, AgeKey::Ticks(_)))
            .collect();
        ticks.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        let (shown, rest) = ticks.split_at(AGES_SHOWN.min(ticks.len()));
        let mut shown = shown.to_vec();
        shown.sort_by(|a, b| a.0.cmp(b.0));
        shown.extend(all.iter().copied().filter(|(k, _)| **k == AgeKey::None));
        let (Some(lo), Some(hi)) = (
            rest.iter().map(|(k, _)| *k).min(),
            rest.iter().map(|(k, _)| *k).max(),
        ) else {
            return text(&shown);
        };
        let n: u64 = rest.iter().map(|(_, v)| **v).sum();
        format!(
            "{}, and {} other ages ({lo} to {hi}) on {n} ticks",
            text(&shown),
            rest.len()
        )
    }
}

/// Ages printed one by one in `check`'s delay line before the rest is summarised.
const AGES_SHOWN: usize = 8;

/// Reads one recorded file, needing the columns of the run's active `axes`; a
/// missing or unreadable file (a needed column absent included) is no rows plus a
/// reason.
fn read_or_reason<T: RecordRow>(
    files: &RunFiles,
    name: &str,
    axes: AxisSet,
    problems: &mut Vec<String>,
) -> Vec<T> {
    match recorder::read_rows::<T>(&files.path(name), axes) {
        Ok(v) => v,
        Err(e) => {
            problems.push(format!("{name}: unreadable ({e})"));
            Vec::new()
        }
    }
}

/// Whether `user1.csv`'s header has the wave drift correction's columns
/// (`wave_du_*`); recordings made before the correction existed do not.
fn wave_correction_recorded(files: &RunFiles) -> bool {
    use std::io::BufRead;
    std::fs::File::open(files.path("user1.csv"))
        .ok()
        .and_then(|f| std::io::BufReader::new(f).lines().next())
        .and_then(|l| l.ok())
        .is_some_and(|h| h.split(',').any(|c| c.starts_with("wave_du_")))
}

/// The server's `session.json` in the run directory: its end reason and text.
fn server_end(files: &RunFiles, problems: &mut Vec<String>) -> Option<ServerEnd> {
    let text = std::fs::read_to_string(files.path("session.json")).ok()?;
    match serde_json::from_str::<serde_json::Value>(&text) {
        Ok(v) => Some(ServerEnd {
            reason: v["end_reason"].as_str().unwrap_or("").to_string(),
            text: v["end_text"].as_str().unwrap_or("").to_string(),
            ve_ticks: v["ve_ticks"].as_u64(),
        }),
        Err(e) => {
            problems.push(format!("session.json is not JSON ({e})"));
            None
        }
    }
}

/// Checks a run directory.
pub fn check_dir(dir: &Path, tolerance: f64) -> Result<CheckOutcome> {
    check_files(&RunFiles::one(dir), tolerance)
}

/// Checks a run whose files may be spread over several directories.
pub fn check_files(files: &RunFiles, tolerance: f64) -> Result<CheckOutcome> {
    let dir = files.out_dir();
    let man = std::fs::read_to_string(files.path("manifest.json"))
        .with_context(|| format!("{}: no manifest.json", files.describe()))?;
    let man: serde_json::Value = serde_json::from_str(&man).context("manifest.json is not JSON")?;
    let cfg: LoopConfig =
        serde_json::from_value(man["config"].clone()).context("manifest.json: bad config")?;
    let mut problems = Vec::new();
    let u1: Vec<UserRow> = read_or_reason(files, "user1.csv", cfg.axes, &mut problems);
    let u2: Vec<UserRow> = read_or_reason(files, "user2.csv", cfg.axes, &mut problems);
    let sv: Vec<ServerRow> = read_or_reason(files, "server.csv", cfg.axes, &mut problems);
    let end = server_end(files, &mut problems);
    let ticks = |r: &[UserRow]| r.iter().map(|r| r.tick).collect::<Vec<u64>>();
    let (t1, t2) = (ticks(&u1), ticks(&u2));
    let ts: Vec<u64> = sv.iter().map(|r| r.tick).collect();
    let mut completeness = sim::check::assess(&sim::check::CompletenessInput {
        planned_ticks: man["duration_ticks"].as_u64(),
        files: vec![
            sim::check::FileTicks {
                name: "user1.csv",
                ticks: &t1,
            },
            sim::check::FileTicks {
                name: "user2.csv",
                ticks: &t2,
            },
            sim::check::FileTicks {
                name: "server.csv",
                ticks: &ts,
            },
        ],
        server_end: end,
        safety_stop_tick: u1
            .iter()
            .chain(&u2)
            .filter(|r| r.flags & FLAG_SAFETY_STOP != 0)
            .map(|r| r.tick)
            .min(),
    });
    if !problems.is_empty() {
        completeness.complete = false;
        completeness.reasons.extend(problems);
    }
    // Runs recorded with the force watchdog name its settings in the manifest.
    let wd = serde_json::from_value(man["watchdog"].clone()).ok();
    // Runs whose devices shaped the force (--impulse-limit, --enable-ramp-ms) say so.
    let shaping = serde_json::from_value(man["device_shaping"].clone()).ok();
    // A wave run recorded before the drift correction existed has no `wave_du`
    // columns: its clients did not correct, so it replays without the correction.
    let correction = if wave_correction_recorded(files) {
        WaveCorrection::Capped
    } else {
        WaveCorrection::Off
    };
    let replay = sim::check::check_replay_corrected(
        &cfg, wd, shaping, correction, &u1, &u2, &sv, tolerance,
    )?;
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
    let effective_delay = vec![EffectiveDelay::of(1, &u1), EffectiveDelay::of(2, &u2)];
    // Name the loop that ran when it is not the predicted one: for either user, fewer
    // than 99 % of ticks used the remote velocity at the predicted d, or the VE force
    // was held on more than 1 % of ticks.
    let differs: Vec<&EffectiveDelay> = effective_delay
        .iter()
        .filter(|e| {
            let at_d = e
                .xj_age_ticks
                .get(&AgeKey::Ticks(pcfg.cross_delays()[e.user - 1] as u64))
                .copied()
                .unwrap_or(0);
            let with_sample = e.ticks - e.xj_age_ticks.get(&AgeKey::None).copied().unwrap_or(0);
            // With a downlink delay every force is a held (older) one by design.
            at_d * 100 < with_sample * 99
                || (!pcfg.has_force_path_delay() && e.c_held_ticks * 100 > e.ticks)
        })
        .collect();
    if !differs.is_empty() {
        let ran: Vec<String> = effective_delay
            .iter()
            .map(|e| {
                format!(
                    "user {} remote velocity mostly {} ticks old (mean {:.2}; predicted d = \
                     {}), VE force held on {} of {} ticks",
                    e.user,
                    e.modal_age().map_or("-".to_string(), |m| m.to_string()),
                    e.mean_age(),
                    pcfg.cross_delays()[e.user - 1],
                    e.c_held_ticks,
                    e.ticks
                )
            })
            .collect();
        jitter_note.push_str(&format!(
            "\n            note: the loop that ran is not the predicted one: {}; the \
             prediction is for the nominal loop",
            ran.join("; ")
        ));
    }
    let settled = sim::check::classify::input_settled_tick(&cfg.profiles);
    let clamped: Vec<bool> = u1
        .iter()
        .zip(&u2)
        .map(|(a, b)| (a.flags | b.flags) & FLAG_CLAMPED != 0)
        .collect();
    let sched = sim::netloop::replay::Schedule::from_rows(
        &u1[..replay.ticks],
        &u2[..replay.ticks],
        &sv[..replay.ticks],
    );
    // A TDPA run whose controller acted is held to "passive by construction", not to
    // the raw loop's Jury verdict (`sim::check::tdpa_verdict`).
    let tdpa_bound = match cfg.scheme {
        sim::netloop::scheme::Scheme::Tdpa {
            alpha_max_ns_per_m,
            controller,
        } => Some(match controller {
            sim::netloop::scheme::TdpaController::Instant => (
                alpha_max_ns_per_m,
                sim::check::tdpa_verdict::TDPA_ENERGY_EPS_J,
            ),
            sim::netloop::scheme::TdpaController::RateBounded => (
                alpha_max_ns_per_m.min(sim::netloop::scheme::tdpa::BOUNDED_ALPHA_MAX_NS_PER_M),
                sim::check::tdpa_verdict::TDPA_CARRIED_EPS_J,
            ),
        }),
        _ => None,
    };
    let mut tdpa_notes = Vec::new();
    let mut axes = Vec::new();
    for axis in Axis::ALL.into_iter().filter(|a| cfg.axes[a.index()]) {
        let mut p = predict(&pcfg, axis)?;
        let tdpa = tdpa_bound.map(|(bound, eps_j)| {
            sim::check::tdpa_prediction(
                p.verdict,
                u1[..replay.ticks]
                    .iter()
                    .chain(&u2[..replay.ticks])
                    .map(|r| (r.alpha_ns_per_m, r.tdpa_w_j)),
                bound,
                eps_j,
            )
        });
        if let Some(t) = &tdpa {
            p.verdict = t.verdict;
            tdpa_notes.push(t.note());
        }
        let acted = tdpa.is_some_and(|t| t.acted());
        let (realized, realized_error) = match sim::check::realized_rate(&cfg, &sched, axis.index())
        {
            Ok(r) => (Some(r), None),
            Err(e) => (None, Some(e.to_string())),
        };
        // Only the ticks all three files hold (the ones the replay verified).
        let c: Vec<f64> = u1[..replay.ticks]
            .iter()
            .map(|r| r.c[axis.index()])
            .collect();
        let clamped = &clamped[..c.len().min(clamped.len())];
        let observed = classify(ClassifyInput {
            c1: &c,
            clamped,
            period_s: cfg.period_s,
            steady_state_n: p.c1_steady_state,
            dominant_freq_rad_s: p.dominant_pole.freq_rad_s,
            predicted_time_constant_s: p.dominant_pole.time_constant_s,
            input_settled_tick: settled,
        });
        // Only the exact (time-invariant) realized rate can overrule an agreement; on a
        // time-varying schedule it is an estimate, printed beside the others.
        let rho_r = realized
            .as_ref()
            .filter(|r| r.time_invariant && !acted)
            .map(|r| r.rho_per_tick);
        let observed_rho = observed
            .growth_rate_per_s
            .is_finite()
            .then(|| (observed.growth_rate_per_s * cfg.period_s).exp());
        // The observed rate is held against the realized one only when no saturation
        // cut the fit short: no clamped tick in the window the class is decided on.
        let saturated_at = sim::check::saturated_in_window(
            clamped,
            observed.window_start_tick,
            observed.window_ticks,
        );
        // Nor when the fit is shorter than half a period of the realized mode, whose
        // phase then bends the envelope's slope (`sim::check::min_rate_span_s`).
        let span_needed = realized
            .as_ref()
            .and_then(|r| sim::check::fit_short_of_half_period(r, &observed));
        let judged_rho =
            observed_rho.filter(|_| saturated_at.is_none() && span_needed.is_none() && !acted);
        axes.push(AxisOutcome {
            axis: axis.suffix().to_string(),
            predicted: p.verdict,
            max_root_modulus: p.max_root_modulus,
            time_constant_s: p.dominant_pole.time_constant_s,
            agree: sim::check::agreement::axis_agrees_with_rates(
                p.verdict,
                rho_r,
                observed.observed,
                judged_rho,
            ),
            rate_check: sim::check::rate_check(rho_r, judged_rho),
            rate_saturated_at_tick: saturated_at,
            rate_span_needed_s: span_needed,
            observed_rho_per_tick: observed_rho,
            realized,
            realized_error,
            observed,
        });
    }
    anyhow::ensure!(!axes.is_empty(), "manifest.json: no active axis");
    let pairs: Vec<_> = axes
        .iter()
        .map(|a| (a.predicted, a.observed.observed))
        .collect();
    // The realized loop can overrule an agreement of the verdict pair (see
    // `axis_agrees_realized`).
    let axis_agree: Vec<Option<bool>> = axes.iter().map(|a| a.agree).collect();
    let j = sim::check::agreement::overrule_by_realized(
        sim::check::judge(&pairs, replay.holds, completeness.complete),
        &axis_agree,
    );
    let one = axes.len() == 1;
    let mut pred_lines = Vec::new();
    let mut obs_lines = Vec::new();
    for a in &axes {
        let tag = if one {
            String::new()
        } else {
            format!(" {}", a.axis)
        };
        pred_lines.push(format!(
            "prediction{tag}: {} (rho = {:.8}, time constant {:.3} s)",
            a.predicted, a.max_root_modulus, a.time_constant_s
        ));
        obs_lines.push(format!(
            "observed{tag}: {} ({})",
            a.observed.observed, a.observed.note
        ));
        obs_lines.push(rates_line(&tag, a, cfg.period_s));
    }
    if let Some(n) = tdpa_notes.first() {
        pred_lines.push(n.clone());
    }
    if let Some(l) = super::wave_drift_line::line(&cfg, wd, shaping, &u1, &u2, &sv) {
        obs_lines.push(l);
    }
    let deadline_misses = vec![
        DeadlineMisses::of(1, &u1, cfg.period_s),
        DeadlineMisses::of(2, &u2, cfg.period_s),
    ];
    let realtime = u1.iter().chain(&u2).any(|r| r.late_us != 0.0);
    let summary = format!(
        "delays: {}\n        {}\n\
         {}\
         complete: {}\n\
         replay: {} ({} ticks, {} of {} values differ, max rel error {:.2e}{})\n\
         {}{}\n\
         {}\n\
         agreement: {}\n\
         outcome: {} (exit {})",
        effective_delay[0].line(),
        effective_delay[1].line(),
        if realtime {
            format!("{}\n", misses_line(&deadline_misses))
        } else {
            String::new()
        },
        if completeness.complete {
            "yes".to_string()
        } else {
            format!("NO: {}", completeness.reasons.join("; "))
        },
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
        pred_lines.join("\n"),
        jitter_note,
        obs_lines.join("\n"),
        match j.agree {
            Some(true) => "prediction and observation agree".to_string(),
            Some(false) => "prediction and observation DISAGREE".to_string(),
            None => "undecided (a marginal prediction or an undecided observation)".to_string(),
        },
        j.status,
        j.status.exit_code()
    );
    let a0 = &axes[0];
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
        a0.predicted,
        a0.observed.observed
    );
    let steady = predict(&pcfg, Axis::X).ok().and_then(|p| p.c1_steady_state);
    let plots = if u1.len() >= 2 && u2.len() >= 2 {
        super::run_plot::write(dir, &u1, &u2, 0, steady, &title)?
    } else {
        Vec::new()
    };
    Ok(CheckOutcome {
        complete: completeness.complete,
        completeness,
        status: j.status,
        exit_code: j.status.exit_code(),
        effective_delay,
        deadline_misses,
        plots,
        replay,
        predicted: a0.predicted,
        max_root_modulus: a0.max_root_modulus,
        time_constant_s: a0.time_constant_s,
        observed: a0.observed.clone(),
        agree: j.agree,
        summary,
        axes,
    })
}

/// The three rates of one axis side by side, per tick and as time constants `T/|ln ρ|`.
fn rates_line(tag: &str, a: &AxisOutcome, period_s: f64) -> String {
    let tau = |rho: f64| {
        if rho > 0.0 && rho != 1.0 {
            format!("{:.3} s", period_s / rho.ln().abs())
        } else {
            "inf".to_string()
        }
    };
    let realized = match (&a.realized, &a.realized_error) {
        (Some(r), _) => format!(
            "realized {:.8}/tick ({}{}){}",
            r.rho_per_tick,
            tau(r.rho_per_tick),
            if !r.time_invariant {
                ", time-varying schedule: an estimate, not judged by"
            } else {
                ""
            },
            match r.bias_n_per_n {
                Some(b) => format!(
                    "; the z = 1 mode is visible: C settles {b:+.3e} N per N of impulse, \
                     marginal in that direction"
                ),
                None => String::new(),
            }
        ),
        (None, Some(e)) => format!("realized not computed ({e})"),
        (None, None) => "realized not computed".to_string(),
    };
    let observed = match (a.observed_rho_per_tick, &a.rate_check) {
        (Some(r), _) if a.rate_saturated_at_tick.is_some() => format!(
            "observed {r:.8}/tick ({}); not held against the realized rate: the force \
             saturated at tick {} in the decided window, which cut the fit short",
            tau(r),
            a.rate_saturated_at_tick.unwrap_or_default()
        ),
        (Some(r), _) if a.rate_span_needed_s.is_some() => format!(
            "observed {r:.8}/tick ({}); not held against the realized rate: the fit spans \
             {:.3} s, less than half a period ({:.3} s) of the realized mode, whose phase \
             then bends the envelope",
            tau(r),
            a.observed.fit_span_s,
            a.rate_span_needed_s.unwrap_or_default()
        ),
        (Some(r), Some(c)) => format!("observed {r:.8}/tick ({}); {}", tau(r), c.describe()),
        (Some(r), None) => format!("observed {r:.8}/tick ({})", tau(r)),
        (None, _) => "observed: no fit".to_string(),
    };
    format!(
        "rates{tag}: predicted {:.8}/tick ({}), {realized}, {observed}",
        a.max_root_modulus,
        tau(a.max_root_modulus)
    )
}

/// Runs `check`; the exit code is the outcome's ([`CheckStatus::exit_code`]): 0
/// agree, 1 replay fails or disagree, 3 undecided or marginal, 4 incomplete (2 is
/// an error: unreadable manifest, bad arguments).
pub fn run(a: &CheckArgs) -> Result<std::process::ExitCode> {
    let files = RunFiles::new(&a.run_dirs)?;
    let o = check_files(&files, a.tolerance)?;
    println!("{}", o.summary);
    for p in &o.plots {
        println!("plot: {}", p.display());
    }
    std::fs::write(
        files.out_dir().join("check.json"),
        serde_json::to_string_pretty(&o)?,
    )?;
    Ok(std::process::ExitCode::from(o.exit_code))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn delay(ages: &[(AgeKey, u64)]) -> EffectiveDelay {
        EffectiveDelay {
            user: 1,
            xj_age_ticks: ages.iter().copied().collect(),
            c_held_ticks: 0,
            ticks: ages.iter().map(|(_, v)| v).sum(),
            playout_late_ticks: 0,
        }
    }

    #[test]
    fn a_few_ages_are_all_printed_an_outage_tail_is_summarised() {
        let few = delay(&[
            (AgeKey::Ticks(1), 990),
            (AgeKey::Ticks(2), 9),
            (AgeKey::None, 1),
        ]);
        assert_eq!(few.ages_text(), "1: 990, 2: 9, none: 1");
        // An outage: one tick at each age 2..=301 beside 2695 ticks at age 1.
        let mut ages = vec![(AgeKey::Ticks(1), 2695), (AgeKey::None, 1)];
        ages.extend((2..=301).map(|a| (AgeKey::Ticks(a), 1)));
        let t = delay(&ages).ages_text();
        assert_eq!(
            t,
            "1: 2695, 2: 1, 3: 1, 4: 1, 5: 1, 6: 1, 7: 1, 8: 1, none: 1, \
             and 293 other ages (9 to 301) on 293 ticks"
        );
    }

    fn rows(late_us: &[f64]) -> Vec<UserRow> {
        late_us
            .iter()
            .enumerate()
            .map(|(i, l)| UserRow {
                tick: i as u64,
                late_us: *l,
                ..UserRow::default()
            })
            .collect()
    }

    #[test]
    fn deadline_misses_count_ticks_past_half_a_period_and_warn_above_one_percent() {
        // T = 1 ms: a miss is a start more than 500 µs late.
        let mut late = vec![0.0; 200];
        late[3] = 500.0; // at the threshold: not a miss
        late[7] = 501.0;
        let m = DeadlineMisses::of(1, &rows(&late), 0.001);
        assert_eq!((m.missed_ticks, m.ticks), (1, 200));
        assert_eq!(m.threshold_us, 500.0);
        let quiet = misses_line(&[m.clone(), DeadlineMisses::of(2, &rows(&[0.0; 10]), 0.001)]);
        assert!(!quiet.contains("WARNING"), "{quiet}");
        assert!(quiet.contains("user 1 1 of 200 (0.50 %)"), "{quiet}");
        // 3 of 200 = 1.5 % > 1 %: a warning, whichever user it is.
        late[8] = 2000.0;
        late[9] = 900.0;
        let bad = DeadlineMisses::of(2, &rows(&late), 0.001);
        assert_eq!(bad.missed_ticks, 3);
        let loud = misses_line(&[DeadlineMisses::of(1, &rows(&[0.0; 10]), 0.001), bad]);
        assert!(loud.contains("WARNING"), "{loud}");
    }

    #[test]
    fn delay_keys_sort_numerically() {
        let mut r = rows(&[0.0; 12]);
        for (i, row) in r.iter_mut().enumerate() {
            // Ages 0, 1, 2, 10 and one tick without a sample.
            row.tick = 100 + i as u64;
            row.xj_tick = match i {
                0 => None,
                1..=3 => Some(row.tick - 10),
                4..=6 => Some(row.tick - 2),
                7..=9 => Some(row.tick - 1),
                _ => Some(row.tick),
            };
        }
        let e = EffectiveDelay::of(1, &r);
        let keys: Vec<String> = e.xj_age_ticks.keys().map(|k| k.to_string()).collect();
        assert_eq!(keys, ["0", "1", "2", "10", "none"]);
        let json = serde_json::to_string(&e.xj_age_ticks).unwrap();
        assert_eq!(json, r#"{"0":2,"1":3,"2":3,"10":3,"none":1}"#);
    }
}
