//! Reproduction of the thesis's Tables 5-1..5-5 (transient response of system 1) and
//! of what can be reproduced of Tables 4-1..4-5 (the (Ke, be) pairs and their
//! stability; their k_v and e_ss columns are not derivable, see below).
//!
//! Every row runs the thesis configuration — x-axis plant (4-37), T = 0.01 s, one tick
//! of delay each way, Ks = 1, R₁ = +1 N and R₂ = −1 N steps — through the same loop code
//! as the networked system, measures `C_1` with [`super::metrics`] (hold
//! reconstruction: `C_1` is held, (4-13)), and puts each value beside the printed one.
//!
//! **Clock.** The thesis's Simulink step is at t = 1 s: its printed times are
//! `1 s + (time after the step)`. This reading is forced by the tables: tp = 1.05 s
//! for k = 10 is our peak at tick 5 after the step (0.05 s), and Mp agrees to four
//! digits there; t_delay is never below 1.01 s. Our times are s after the step; the
//! comparison subtracts [`THESIS_STEP_TIME_S`] from the printed value, and relative
//! errors are on those step-relative times (comparing absolute clocks would hide
//! errors behind the 1 s offset).
//!
//! **Agreement.** A cell "agrees" when `Mp` is within [`MP_REL_TOL`], a time within
//! one sample period [`THESIS_PERIOD_S`] or [`TIME_REL_TOL`], and e(∞) within
//! [`E_INF_ABS_TOL_N`]. These are resolution statements, not fits; a cell that does
//! not agree carries a note.

use super::loop_response::{
    c1_step_response, horizon_ticks, ramp_tail, LoopResponseError, MAX_HORIZON_TICKS,
};
use super::metrics::{step_metrics, MetricsError, MetricsOptions, NormalisedResponse, StepMetrics};
use super::steady::{FinalValue, TailOptions};
use super::thesis_data::{
    PrintedSteadyState, PrintedTransient, TABLE_4_1, TABLE_4_2, TABLE_4_3, TABLE_4_4, TABLE_4_5,
    TABLE_5_1, TABLE_5_2, TABLE_5_3, TABLE_5_4, TABLE_5_5, TEXT_K1,
};
use crate::netloop::{ForceHold, ForceProfile, LoopConfig};
use crate::plant::{Axis, PlantSpec};
use crate::predict::{predict, PredictError, Prediction};
use crate::stability::Verdict;
use serde::Serialize;

/// Time of the step on the thesis's Simulink clock, s.
pub const THESIS_STEP_TIME_S: f64 = 1.0;
/// Sample period of the thesis's analysis and simulation, s (§4.3).
pub const THESIS_PERIOD_S: f64 = 0.01;
/// One tick of delay each way (D(z) = 1/z, (4-19)).
pub const THESIS_DELAY_TICKS: usize = 1;
/// Plant input gain, "Ks = 1" (§4.4).
pub const THESIS_KS: f64 = 1.0;
/// Mp agreement: 1e-3 relative. The thesis's Simulink model integrates the continuous
/// plant with a variable-step solver whose default relative tolerance is 1e-3, and
/// prints 4-5 significant digits.
pub const MP_REL_TOL: f64 = 1e-3;
/// Time agreement beyond one sample period: 1 % relative (the slow closed-loop mode,
/// ρ ≈ 0.9995, turns a 1e-3 relative error of the solver into percent-level changes
/// of a settling time read from its tail).
pub const TIME_REL_TOL: f64 = 0.01;
/// e(∞) agreement, N.
pub const E_INF_ABS_TOL_N: f64 = 1e-6;

/// Why a table could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TableError {
    /// The prediction failed.
    #[error(transparent)]
    Predict(#[from] PredictError),
    /// The loop could not be run.
    #[error(transparent)]
    Response(#[from] LoopResponseError),
    /// The metrics could not be computed at all.
    #[error(transparent)]
    Metrics(#[from] MetricsError),
}

/// The thesis configuration of one row: x-axis thesis plant, T = 0.01 s, d = 1,
/// Ks = 1, VE spring `k_n_per_m` (N/m) and damper `b_n_s_per_m` (N·s/m), coupling
/// `ke_n_per_m`, `be_n_s_per_m`, R₁ = +1 N and R₂ = −1 N steps at tick 0.
pub fn thesis_config(
    k_n_per_m: f64,
    b_n_s_per_m: f64,
    ke_n_per_m: f64,
    be_n_s_per_m: f64,
) -> LoopConfig {
    LoopConfig::symmetric(
        PlantSpec::Thesis(Axis::X),
        THESIS_PERIOD_S,
        THESIS_DELAY_TICKS,
        ke_n_per_m,
        be_n_s_per_m,
        k_n_per_m,
        b_n_s_per_m,
        THESIS_KS,
    )
}

/// The parameters of a row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RowConfig {
    /// VE spring k, N/m.
    pub k_n_per_m: f64,
    /// VE damper b, N·s/m.
    pub b_n_s_per_m: f64,
    /// Coupling spring Ke, N/m.
    pub ke_n_per_m: f64,
    /// Coupling damper be, N·s/m.
    pub be_n_s_per_m: f64,
    /// Ks.
    pub ks: f64,
    /// T, s.
    pub period_s: f64,
    /// Delay each way, ticks.
    pub delay_ticks: usize,
}

impl RowConfig {
    fn new(k: f64, b: f64, ke: f64, be: f64) -> RowConfig {
        RowConfig {
            k_n_per_m: k,
            b_n_s_per_m: b,
            ke_n_per_m: ke,
            be_n_s_per_m: be,
            ks: THESIS_KS,
            period_s: THESIS_PERIOD_S,
            delay_ticks: THESIS_DELAY_TICKS,
        }
    }
}

/// Our value of one cell.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Ours {
    /// A value (times in s after the step).
    Value(f64),
    /// The metric exists but this response has none (e.g. no overshoot).
    Unavailable {
        /// Why.
        reason: String,
    },
    /// The quantity cannot be derived from the thesis's text.
    NotDerivable {
        /// Why.
        reason: String,
    },
}

impl Ours {
    /// The value, if any.
    pub fn value(&self) -> Option<f64> {
        match self {
            Ours::Value(v) => Some(*v),
            _ => None,
        }
    }
}

/// One column of one row: ours beside the thesis's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// Column name as in the thesis.
    pub column: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// The definition behind our value.
    pub reading: &'static str,
    /// Our value (times: s after the step).
    pub ours: Ours,
    /// Our value on the thesis's clock (times + 1 s; other columns unchanged).
    pub ours_thesis_clock: Option<f64>,
    /// The printed value (None: printed "-").
    pub thesis_printed: Option<f64>,
    /// The printed value in our convention (times − 1 s).
    pub thesis_comparable: Option<f64>,
    /// `ours − thesis_comparable`.
    pub abs_error: Option<f64>,
    /// `|ours − thesis_comparable| / |thesis_comparable|` (None if the latter is 0).
    pub rel_error: Option<f64>,
    /// Whether they agree (module docs), None when there is nothing to compare.
    pub agrees: Option<bool>,
    /// How they agree: [`Agreement::WithinOneSample`] marks a time that agrees only
    /// by the one-sample tolerance while its relative error exceeds [`TIME_REL_TOL`]
    /// (e.g. 0.02 s against 0.01 s: relative error 1.0), which the index must not
    /// print as plain agreement.
    pub agreement: Agreement,
    /// Why they differ, or what a "-" means here.
    pub note: Option<String>,
}

/// The kind of agreement of a [`Cell`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Agreement {
    /// Within the column's tolerance (times: relative error ≤ [`TIME_REL_TOL`], or
    /// equal to 1e-9 s).
    Agrees,
    /// A time one sample period or less apart, with a relative error above
    /// [`TIME_REL_TOL`]: the same to the table's resolution, not an agreement of value.
    WithinOneSample,
    /// Outside the tolerance.
    Differs,
    /// Nothing to compare (a "-" on either side, or not derivable).
    NotCompared,
}

/// One row of Tables 5-1..5-5.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TransientRow {
    /// "5-1" .. "5-5".
    pub table: &'static str,
    /// The figure of chapter 5 showing this response, if any.
    pub figure: Option<&'static str>,
    /// Parameters.
    pub config: RowConfig,
    /// Jury verdict of the loop.
    pub verdict: Verdict,
    /// Largest pole modulus ρ.
    pub max_root_modulus: f64,
    /// How the final value was obtained.
    pub final_value_source: &'static str,
    /// Length of the simulated record, s after the step.
    pub record_end_s: f64,
    /// First time C_1 reaches 0.1 % of its final value, s after the step (a
    /// diagnostic for the thesis's t_delay column, see `docs/transient.md`).
    pub onset_0p1pct_s: Option<f64>,
    /// All our metrics (including tr(10–90 %), tr(0–100 %) and the overshoot in %).
    pub metrics: StepMetrics,
    /// The columns of the printed table.
    pub cells: Vec<Cell>,
    /// Remarks on the row (thesis inconsistencies, marginal loops).
    pub notes: Vec<String>,
}

/// A reproduced table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TransientTable {
    /// "5-1" .. "5-5".
    pub id: &'static str,
    /// The thesis's caption.
    pub title: &'static str,
    /// Rows in printed order.
    pub rows: Vec<TransientRow>,
}

/// Reading of Mp.
pub const READING_MP: &str =
    "peak value of C1 (N) at its first maximum; none ('-') when C1 never exceeds its final value";
/// Reading of tp.
pub const READING_TP: &str = "time of the first maximum of C1, s after the step";
/// Reading of ts.
pub const READING_TS: &str =
    "first sample after which |R1 − C1| ≤ p·|R1| (the thesis: 'error against the input') to the end of the record, s after the step; the classical band around the final value gives the same whenever e(∞) = 0 (classical values in `metrics`)";
/// Reading of t_r.
pub const READING_TR: &str =
    "time C1 first reaches 90 % of its final value, s after the step (the thesis's t_r; tr(10-90 %) and tr(0-100 %) are in `metrics`)";
/// Reading of t_delay. The thesis never defines it. This reading reproduces all 25
/// printed values (`sim/tests/thesis_transient.rs`); the classical 50 % time matches
/// 2 of them and is its own column, [`READING_T50`].
pub const READING_TDELAY: &str =
    "first sample at or above 0.1 % of C1's final value, s after the step (the thesis never defines t_delay; this reading reproduces all 25 printed values, the classical 50 % time only 2: it is column t_50)";
/// Reading of t_50, the classical delay time (not a thesis column).
pub const READING_T50: &str =
    "classical delay time: C1 first reaches 50 % of its final value, s after the step (not a thesis column; shown beside the thesis's t_delay)";
/// Reading of e(∞).
pub const READING_EINF: &str =
    "R1 − C1ss, N, with C1ss from the final-value theorem on the loop (steady_state_c1)";

/// Why t_d is not derivable.
pub const TD_NOT_DERIVABLE: &str = "the thesis names a 'duplicating time' t_d without defining it anywhere; it is not a standard step-response metric and no definition can be read off the text, so none is guessed";

fn thesis_relative(printed: Option<f64>, is_time: bool) -> Option<f64> {
    printed.map(|v| if is_time { v - THESIS_STEP_TIME_S } else { v })
}

#[allow(clippy::too_many_arguments)]
fn cell(
    column: &'static str,
    unit: &'static str,
    reading: &'static str,
    ours: Ours,
    printed: Option<f64>,
    is_time: bool,
    agree: impl Fn(f64, f64) -> bool,
) -> Cell {
    let comparable = thesis_relative(printed, is_time);
    let v = ours.value();
    let (abs_error, rel_error, agrees) = match (v, comparable) {
        (Some(o), Some(t)) => (
            Some(o - t),
            (t != 0.0).then(|| (o - t).abs() / t.abs()),
            Some(agree(o, t)),
        ),
        _ => (None, None, None),
    };
    let note = match (&ours, printed) {
        (Ours::Value(_), Some(_)) if agrees == Some(false) => Some(format!(
            "differs by {:+.4} {unit}{}",
            abs_error.unwrap_or(0.0),
            rel_error.map_or(String::new(), |r| format!(" ({:.1} %)", 100.0 * r))
        )),
        (Ours::Value(_), None) => {
            Some("thesis prints '-' here but our response has a value".into())
        }
        (Ours::Unavailable { reason }, None) => {
            Some(format!("both without a value (thesis '-'; ours: {reason})"))
        }
        (Ours::Unavailable { reason }, Some(_)) => {
            Some(format!("thesis has a value; ours: {reason}"))
        }
        (Ours::NotDerivable { reason }, _) => Some(format!("not derivable: {reason}")),
        _ => None,
    };
    Cell {
        column,
        unit,
        reading,
        ours_thesis_clock: v.map(|o| if is_time { o + THESIS_STEP_TIME_S } else { o }),
        ours,
        thesis_printed: printed,
        thesis_comparable: comparable,
        abs_error,
        rel_error,
        agrees,
        agreement: agreement_of(agrees, is_time, abs_error, rel_error),
        note,
    }
}

fn agreement_of(
    agrees: Option<bool>,
    is_time: bool,
    abs_error: Option<f64>,
    rel_error: Option<f64>,
) -> Agreement {
    match agrees {
        None => Agreement::NotCompared,
        Some(false) => Agreement::Differs,
        Some(true) => {
            let exact = abs_error.is_some_and(|e| e.abs() <= 1e-9);
            let rel_ok = rel_error.is_none_or(|r| r <= TIME_REL_TOL);
            if is_time && !exact && !rel_ok {
                Agreement::WithinOneSample
            } else {
                Agreement::Agrees
            }
        }
    }
}

fn time_agrees(o: f64, t: f64) -> bool {
    (o - t).abs() <= THESIS_PERIOD_S + 1e-9 || (o - t).abs() <= TIME_REL_TOL * t.abs()
}

fn ours_of(r: &Result<f64, super::metrics::Unavailable>) -> Ours {
    match r {
        Ok(v) => Ours::Value(*v),
        Err(e) => Ours::Unavailable {
            reason: e.to_string(),
        },
    }
}

fn thesis_notes(p: &PrintedTransient, table: &[PrintedTransient]) -> Vec<String> {
    let mut notes = Vec::new();
    if let (Some(tp), Some(tr), Some(mp)) = (p.tp, p.tr, p.mp) {
        if tp < tr && mp > 1.0 {
            notes.push(format!(
                "thesis inconsistency: tp = {tp} s precedes its own t_r = {tr} s, but a peak above the final value cannot come before the response first reaches 90 % of it"
            ));
        }
    }
    if let (Some(a), Some(b)) = (p.ts5, p.ts2) {
        if a > b {
            notes.push(format!(
                "thesis inconsistency: ts(5 %) = {a} s > ts(2 %) = {b} s, impossible since the 2 % band lies inside the 5 % band"
            ));
        }
    }
    if let Some(ts2) = p.ts2 {
        for q in table {
            if q.k != p.k && q.b == p.b && q.ts2 == Some(ts2) {
                notes.push(format!(
                    "thesis prints the same ts(2 %) = {ts2} s for k = {} N/m (a copied value?)",
                    q.k
                ));
            }
        }
    }
    if p.ke == 0.0 {
        notes.push("Ke = 0: D(1) = 0, a closed-loop pole at z = 1 (marginal); nothing restores the force balance, so C1 settles to a value set by the transient, not to 1 N; the final value is estimated from the record's tail".into());
    }
    notes
}

/// Reproduces one printed row of Tables 5-x.
pub fn transient_row(
    table_id: &'static str,
    figure: Option<&'static str>,
    p: &PrintedTransient,
    table: &[PrintedTransient],
) -> Result<TransientRow, TableError> {
    let cfg = thesis_config(p.k, p.b, p.ke, p.be);
    let pred = predict(&cfg, Axis::X)?;
    let ticks = horizon_ticks(&pred, cfg.period_s);
    let resp = c1_step_response(&cfg, ticks)?;
    let (fv, source) = match pred.c1_steady_state {
        Some(v) => (
            FinalValue::Known(v),
            "final-value theorem (steady_state_c1): force balance of the stable loop",
        ),
        None => (
            FinalValue::FromTail(TailOptions::default()),
            "tail of the record (no analytic steady state: the loop is not asymptotically stable)",
        ),
    };
    let opts = MetricsOptions::default();
    let m = step_metrics(&resp, fv, &opts)?;
    let onset = NormalisedResponse::new(&resp, m.final_value)?
        .first_crossing_s(1e-3, m.reconstruction)
        .ok();
    let r1 = match cfg.profiles[0] {
        ForceProfile::Step { amplitude_n, .. } => amplitude_n,
        _ => return Err(LoopResponseError::NotAStep.into()),
    };
    let vs_input = NormalisedResponse::new(&resp, r1)?;
    let ts_vs_input =
        |band: f64| vs_input.settling_time_s(band, opts.reconstruction, opts.min_settled_fraction);
    let mut cells = Vec::new();
    if let Some(e) = p.e_inf {
        cells.push(cell(
            "e(∞)",
            "N",
            READING_EINF,
            Ours::Value(r1 - m.final_value),
            Some(e),
            false,
            |o, t| (o - t).abs() <= E_INF_ABS_TOL_N,
        ));
    }
    let peak_v = m.peak.clone().map(|pk| pk.value);
    let peak_t = m.peak.clone().map(|pk| pk.time_s);
    cells.push(cell(
        "Mp",
        "N",
        READING_MP,
        ours_of(&peak_v),
        p.mp,
        false,
        |o, t| (o - t).abs() <= MP_REL_TOL * t.abs(),
    ));
    let mut tp = cell(
        "tp",
        "s",
        READING_TP,
        ours_of(&peak_t),
        p.tp,
        true,
        time_agrees,
    );
    if let (Some(false), Some(t)) = (tp.agrees, tp.thesis_comparable) {
        let i = (t / cfg.period_s).round();
        if let Some(v) = (i >= 0.0).then(|| resp.values().get(i as usize)).flatten() {
            tp.note = Some(format!(
                "{}; our C1 at the printed tp is {v:.4} N, not a peak",
                tp.note.unwrap_or_default()
            ));
        }
    }
    cells.push(tp);
    cells.push(cell(
        "ts(5%)",
        "s",
        READING_TS,
        ours_of(&ts_vs_input(0.05)),
        p.ts5,
        true,
        time_agrees,
    ));
    cells.push(cell(
        "ts(2%)",
        "s",
        READING_TS,
        ours_of(&ts_vs_input(0.02)),
        p.ts2,
        true,
        time_agrees,
    ));
    cells.push(cell(
        "t_d",
        "s",
        "not derivable",
        Ours::NotDerivable {
            reason: TD_NOT_DERIVABLE.into(),
        },
        p.td,
        true,
        time_agrees,
    ));
    cells.push(cell(
        "t_r",
        "s",
        READING_TR,
        ours_of(&m.time_to_90pct_s),
        p.tr,
        true,
        time_agrees,
    ));
    let onset_ours = match onset {
        Some(v) => Ours::Value(v),
        None => Ours::Unavailable {
            reason: "C1 never reaches 0.1 % of its final value in the record".into(),
        },
    };
    let mut td = cell(
        "t_delay",
        "s",
        READING_TDELAY,
        onset_ours,
        p.tdelay,
        true,
        time_agrees,
    );
    if td.abs_error.is_some_and(|e| e.abs() > 1e-9) {
        let head = td.note.map_or(String::new(), |n| format!("{n}; "));
        td.note = Some(format!(
            "{head}the printed t_delay is not the 0.1 % onset here"
        ));
    }
    cells.push(td);
    let mut t50 = cell(
        "t_50",
        "s",
        READING_T50,
        ours_of(&m.delay_50pct_s),
        None,
        true,
        time_agrees,
    );
    t50.note = Some(match p.tdelay {
        Some(t) => format!(
            "not a thesis column; the printed t_delay {t} s is {} the 50 % time",
            if t50.ours_thesis_clock.is_some_and(|o| (o - t).abs() <= 1e-9) {
                "also"
            } else {
                "not"
            }
        ),
        None => "not a thesis column".into(),
    });
    cells.push(t50);
    let mut notes = thesis_notes(p, table);
    for band in [0.05, 0.02] {
        let gap = ((r1 - m.final_value).abs() - band * r1.abs()).abs();
        if ts_vs_input(band).is_err() && gap < 1e-3 * r1.abs() {
            notes.push(format!(
                "borderline: C1(∞) = {:.5} N lies {gap:.1e} N from the edge of the ±{} % band around R1, so a model difference of that size decides whether ts({} %) exists",
                m.final_value,
                100.0 * band,
                100.0 * band
            ));
        }
    }
    if (r1 - m.final_value).abs() > E_INF_ABS_TOL_N {
        notes.push(format!(
                "e(∞) = R1 − C1(∞) = {:.6} N ≠ 0: ts is measured against the input (thesis wording); against the final value it is {} / {} s (5 % / 2 %)",
                r1 - m.final_value,
                m.settling_5pct_s.as_ref().map_or("-".into(), |v| format!("{v:.2}")),
                m.settling_2pct_s.as_ref().map_or("-".into(), |v| format!("{v:.2}")),
            ));
    }
    Ok(TransientRow {
        table: table_id,
        figure,
        config: RowConfig::new(p.k, p.b, p.ke, p.be),
        verdict: pred.verdict,
        max_root_modulus: pred.max_root_modulus,
        final_value_source: source,
        record_end_s: resp.end_s(),
        onset_0p1pct_s: onset,
        metrics: m,
        cells,
        notes,
    })
}

/// Figures of chapter 5 for each printed row (None: the thesis shows no figure).
fn figure_of(table: &str, p: &PrintedTransient) -> Option<&'static str> {
    super::figures::FIGURES
        .iter()
        .find(|f| f.table == table && f.k == p.k && f.b == p.b)
        .map(|f| f.id)
}

fn build(
    id: &'static str,
    title: &'static str,
    rows: &[PrintedTransient],
) -> Result<TransientTable, TableError> {
    let rows = rows
        .iter()
        .map(|p| transient_row(id, figure_of(id, p), p, rows))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(TransientTable { id, title, rows })
}

/// Table 5-1: the complete response of system 1 for k ≥ 1 (spring VE).
pub fn table_5_1() -> Result<TransientTable, TableError> {
    build(
        "5-1",
        "The complete response of system 1 for different k >= 1",
        &TABLE_5_1,
    )
}

/// Table 5-2: the complete response of system 1 for k < 1 (spring VE).
pub fn table_5_2() -> Result<TransientTable, TableError> {
    build(
        "5-2",
        "The complete response of system 1 for different k < 1",
        &TABLE_5_2,
    )
}

/// Table 5-3: case I, k = 0.05 N/m, spring-damper VE.
pub fn table_5_3() -> Result<TransientTable, TableError> {
    build(
        "5-3",
        "The response of system 1 for case I with k = 0.05 (N/m)",
        &TABLE_5_3,
    )
}

/// Table 5-4: case II, k = 1 N/m, spring-damper VE.
pub fn table_5_4() -> Result<TransientTable, TableError> {
    build(
        "5-4",
        "The response of system 1 for case II with k = 1 (N/m)",
        &TABLE_5_4,
    )
}

/// Table 5-5: case III, k = 30 N/m, spring-damper VE.
pub fn table_5_5() -> Result<TransientTable, TableError> {
    build(
        "5-5",
        "The response of system 1 for case III with k = 30 (N/m)",
        &TABLE_5_5,
    )
}

/// Tables 5-1..5-5 in order.
pub fn tables_5() -> Result<Vec<TransientTable>, TableError> {
    Ok(vec![
        table_5_1()?,
        table_5_2()?,
        table_5_3()?,
        table_5_4()?,
        table_5_5()?,
    ])
}

/// Why k_v is not derivable.
pub const KV_NOT_DERIVABLE: &str = "(4-61)/(4-62) define k_v only implicitly through e_ss = DC(∞)/k_v, and the printed expressions are the result of no stated computation: rows of the same structure have erratically different coefficients (the Ke coefficient of the denominator is −62.381 at k = 10, −1871.436 at k = 15, −249.53 at k = 20), and (4-63) and (4-64) differ (62.381 vs 62.281) although the loop is symmetric";
/// Why e_ss is not derivable.
pub const ESS_NOT_DERIVABLE: &str = "the printed e_ss(∞) is, in most rows, 1/k_v of the printed k_v (DC(∞) = 1 for a unit ramp), so it inherits k_v's problem; several values are negative or hundreds of N for stable loops, whereas the force balance of the loop with the ramp held per tick gives a positive 1/(4 k Ke Ks g) (our ramp error, reported beside it), and under the continuous ramp of (4-58) C1 outruns R1 (DC(∞) ≠ 1), so (4-62)'s limit is infinite";

/// One row of Tables 4-1..4-5 (or the k = 1 result of §4.5).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SteadyStateRow {
    /// "4-1" .. "4-5", or "§4.5 (4-63)".
    pub table: &'static str,
    /// Parameters (the thesis's (Ke, be) pair for this VE).
    pub config: RowConfig,
    /// Our Jury verdict for the pair.
    pub verdict: Verdict,
    /// Largest pole modulus ρ.
    pub max_root_modulus: f64,
    /// What the thesis claims: the pair was picked from its Jury-stable region.
    pub thesis_verdict: Verdict,
    /// Whether our verdict is the thesis's.
    pub verdict_agrees: bool,
    /// Step steady state C1ss, N ((4-56): 1 N), None if the loop has none.
    pub c1_step_steady_state_n: Option<f64>,
    /// The printed k_v formula.
    pub kv_printed: &'static str,
    /// The printed k_v evaluated at the row's (Ke, be).
    pub kv_printed_value: Option<f64>,
    /// Our k_v: not derivable.
    pub kv_ours: Ours,
    /// The printed e_ss(∞), N.
    pub e_ss_printed_n: f64,
    /// 1/k_v of the printed formula (what (4-62) gives with DC(∞) = 1), N.
    pub e_ss_from_printed_kv_n: Option<f64>,
    /// |printed e_ss − 1/k_v| / |printed e_ss|: the thesis's internal consistency.
    pub e_ss_vs_printed_kv_rel: Option<f64>,
    /// Our e_ss: not derivable.
    pub e_ss_ours: Ours,
    /// Independent quantity: our loop's steady-state error `R_1 − C_1` under unit
    /// ramps ±1 N/s (the inputs of (4-58)) **held per tick** ([`ForceHold::PerTick`],
    /// a staircase: what a networked run does), N.
    pub ramp_error_our_loop_n: Ours,
    /// The same error under the **continuous ramp** of (4-58) ([`ForceHold::Linear`]),
    /// N: unavailable wherever `C_1` outruns `R_1` (every row: the error drifts, see
    /// [`SteadyStateRow::ramp_dc_continuous`]).
    pub ramp_error_continuous_n: Ours,
    /// (4-61)'s `DC(∞)`, `C_1`'s slope per unit ramp slope, under the continuous ramp
    /// (None if it did not settle); 1 under the held ramp.
    pub ramp_dc_continuous: Option<f64>,
    /// Remarks.
    pub notes: Vec<String>,
}

/// A reproduced Table 4-x.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SteadyStateTable {
    /// "4-1" .. "4-5" or "§4.5".
    pub id: &'static str,
    /// The thesis's caption.
    pub title: &'static str,
    /// Rows in printed order.
    pub rows: Vec<SteadyStateRow>,
}

/// Reproduces one printed row of Tables 4-x.
pub fn steady_state_row(
    table_id: &'static str,
    p: &PrintedSteadyState,
) -> Result<SteadyStateRow, TableError> {
    let cfg = thesis_config(p.k, p.b, p.ke, p.be);
    let pred: Prediction = predict(&cfg, Axis::X)?;
    let kv = p.kv.eval(p.ke, p.be);
    let inv = kv.filter(|v| *v != 0.0).map(|v| 1.0 / v);
    // Twice the step horizon (30 time constants): the ramp error starts at 0 and its
    // slow mode has the size of the error itself, which must be flat to 1e-6.
    let ticks = (2 * horizon_ticks(&pred, cfg.period_s)).min(MAX_HORIZON_TICKS);
    let ramp = ramp_tail(&cfg, 1.0, ticks)?.error_n;
    let continuous = ramp_tail(
        &LoopConfig {
            force_hold: ForceHold::Linear,
            ..cfg.clone()
        },
        1.0,
        ticks,
    )?;
    let ramp_error_continuous_n = match (continuous.error_n, continuous.dc_slope_ratio) {
        (Some(e), _) => Ours::Value(e),
        (None, Some(dc)) => Ours::Unavailable {
            reason: format!(
                "no finite e_ss under the continuous ramp: C1 rises at DC(∞) = {dc:.7} N/s per N/s, so R1 − C1 drifts by {:.3e} N/s without bound",
                1.0 - dc
            ),
        },
        (None, None) => Ours::Unavailable {
            reason: if p.ke == 0.0 {
                "does not converge: with Ke = 0 (pole at z = 1) neither the error nor C1's slope settles".into()
            } else {
                "does not converge within the record".into()
            },
        },
    };
    let ramp_error_our_loop_n = match ramp {
        Some(e) => Ours::Value(e),
        None => Ours::Unavailable {
            reason: if p.ke == 0.0 {
                "does not converge: with Ke = 0 nothing opposes a steady deflection (pole at z = 1), the ramp error grows without bound".into()
            } else {
                "does not converge within the record".into()
            },
        },
    };
    let mut notes = Vec::new();
    if pred.verdict != Verdict::Stable {
        notes.push(format!(
            "our Jury verdict is {} (ρ = {:.9}): the thesis lists this pair as a best stable choice",
            pred.verdict, pred.max_root_modulus
        ));
    }
    if p.be == 0.0 {
        notes.push("printed be = 0 ('.0' in Table 4-3): used as 0".into());
    }
    Ok(SteadyStateRow {
        table: table_id,
        config: RowConfig::new(p.k, p.b, p.ke, p.be),
        verdict: pred.verdict,
        max_root_modulus: pred.max_root_modulus,
        thesis_verdict: Verdict::Stable,
        verdict_agrees: pred.verdict == Verdict::Stable,
        c1_step_steady_state_n: pred.c1_steady_state,
        kv_printed: p.kv.text,
        kv_printed_value: kv,
        kv_ours: Ours::NotDerivable {
            reason: KV_NOT_DERIVABLE.into(),
        },
        e_ss_printed_n: p.e_ss,
        e_ss_from_printed_kv_n: inv,
        e_ss_vs_printed_kv_rel: inv.map(|i| (p.e_ss - i).abs() / p.e_ss.abs()),
        e_ss_ours: Ours::NotDerivable {
            reason: ESS_NOT_DERIVABLE.into(),
        },
        ramp_error_our_loop_n,
        ramp_error_continuous_n,
        ramp_dc_continuous: continuous.dc_slope_ratio,
        notes,
    })
}

fn build4(
    id: &'static str,
    title: &'static str,
    rows: &[PrintedSteadyState],
) -> Result<SteadyStateTable, TableError> {
    let rows = rows
        .iter()
        .map(|p| steady_state_row(id, p))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(SteadyStateTable { id, title, rows })
}

/// The k = 1 result of §4.5 ((4-63), Ke = 1, be = 17, e_ss = 0.4355), which Table 4-1
/// does not repeat.
pub fn text_k1() -> Result<SteadyStateTable, TableError> {
    build4("§4.5", "k = 1 N/m, (4-63) and the text of §4.5", &[TEXT_K1])
}

/// Table 4-1: steady state error for k > 1 N/m (spring VE).
pub fn table_4_1() -> Result<SteadyStateTable, TableError> {
    build4("4-1", "Steady state error for k > 1 N/m", &TABLE_4_1)
}

/// Table 4-2: steady state error for k < 1 N/m (spring VE).
pub fn table_4_2() -> Result<SteadyStateTable, TableError> {
    build4("4-2", "Steady state error for k < 1 N/m", &TABLE_4_2)
}

/// Table 4-3: best (Ke, be) for k = 0.05 N/m (spring-damper VE).
pub fn table_4_3() -> Result<SteadyStateTable, TableError> {
    build4(
        "4-3",
        "The best values for (Ke, be) for the case with k = 0.05 N/m",
        &TABLE_4_3,
    )
}

/// Table 4-4: best (Ke, be) for k = 1 N/m (spring-damper VE).
pub fn table_4_4() -> Result<SteadyStateTable, TableError> {
    build4(
        "4-4",
        "The best values for (Ke, be) for the case with k = 1 N/m",
        &TABLE_4_4,
    )
}

/// Table 4-5: best (Ke, be) for k = 30 N/m (spring-damper VE).
pub fn table_4_5() -> Result<SteadyStateTable, TableError> {
    build4(
        "4-5",
        "The best values (Ke, be) for the case with k = 30 N/m",
        &TABLE_4_5,
    )
}

/// The §4.5 k = 1 row and Tables 4-1..4-5 in order.
pub fn tables_4() -> Result<Vec<SteadyStateTable>, TableError> {
    Ok(vec![
        text_k1()?,
        table_4_1()?,
        table_4_2()?,
        table_4_3()?,
        table_4_4()?,
        table_4_5()?,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_compare_step_relative_times() {
        let c = cell(
            "tp",
            "s",
            READING_TP,
            Ours::Value(0.05),
            Some(1.05),
            true,
            time_agrees,
        );
        assert!((c.thesis_comparable.unwrap() - 0.05).abs() < 1e-12);
        assert!((c.ours_thesis_clock.unwrap() - 1.05).abs() < 1e-12);
        assert!(c.abs_error.unwrap().abs() < 1e-12);
        assert_eq!(c.agrees, Some(true));
        assert_eq!(c.note, None);
        // 0.25 vs 0.28 after the step: three samples apart, 12 %.
        let c = cell(
            "tp",
            "s",
            READING_TP,
            Ours::Value(0.28),
            Some(1.25),
            true,
            time_agrees,
        );
        assert_eq!(c.agrees, Some(false));
        assert!((c.rel_error.unwrap() - 0.12).abs() < 1e-9);
        assert!(c.note.unwrap().starts_with("differs"));
    }

    #[test]
    fn dashes_and_missing_values_are_explained() {
        let none = Ours::Unavailable {
            reason: "no overshoot".into(),
        };
        let c = cell("Mp", "N", READING_MP, none.clone(), None, false, |_, _| {
            true
        });
        assert_eq!(c.agrees, None);
        assert!(c.note.unwrap().contains("both without a value"));
        let c = cell(
            "Mp",
            "N",
            READING_MP,
            Ours::Value(1.1),
            None,
            false,
            |_, _| true,
        );
        assert!(c.note.unwrap().contains("thesis prints '-'"));
        let c = cell("Mp", "N", READING_MP, none, Some(1.1), false, |_, _| true);
        assert!(c.note.unwrap().contains("thesis has a value"));
        // e(∞) = 0 printed: no relative error, absolute comparison.
        let c = cell(
            "e(∞)",
            "N",
            READING_EINF,
            Ours::Value(0.0),
            Some(0.0),
            false,
            |o, t| (o - t).abs() <= E_INF_ABS_TOL_N,
        );
        assert_eq!((c.rel_error, c.agrees), (None, Some(true)));
    }

    #[test]
    fn thesis_inconsistencies_are_detected() {
        let k35 = &TABLE_5_1[7];
        assert_eq!(k35.k, 35.0);
        let n = thesis_notes(k35, &TABLE_5_1);
        assert!(n.iter().any(|s| s.contains("ts(5 %) = 38.395 s > ts(2 %)")));
        assert!(n.iter().any(|s| s.contains("k = 40 N/m")));
        let k10 = &TABLE_5_1[2];
        assert!(thesis_notes(k10, &TABLE_5_1).is_empty());
    }

    #[test]
    fn thesis_configuration() {
        let c = thesis_config(10.0, 0.5, 1.0, 17.0);
        assert_eq!(c.period_s, 0.01);
        assert_eq!(c.delays, [1, 1]);
        assert_eq!(c.ks, 1.0);
        assert_eq!((c.ve.k, c.ve.b), (10.0, 0.5));
        assert_eq!((c.couplings[0].ke, c.couplings[0].be), (1.0, 17.0));
        assert!(c.is_symmetric());
    }
}
