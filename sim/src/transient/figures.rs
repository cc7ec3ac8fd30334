//! The data of Figures 5-1..5-19, which are missing from the seed text: for each
//! figure, the time series it shows according to the thesis text.
//!
//! §5.2.1: "In these plots, system 1 represents the reflected system feedback to
//! user 1, and system 2 represents the reflected system feedback to user 2." So each
//! figure shows `C_1` and `C_2` (N) against time, for the configuration its caption
//! names, with (Ke, be) from the matching Table 4-x row. The time axis is the
//! thesis's Simulink clock: 0 to 1 s before the step (forces 0), step at
//! [`THESIS_STEP_TIME_S`]. The thesis does not say how long its plots run; we show
//! until `1 s + max(2 s, 1.5·ts(2 %))`, or the whole simulated record when ts(2 %) is
//! unavailable (our choice, stated in each figure's note).

use super::loop_response::{horizon_ticks, reflected_forces_n};
use super::metrics::{step_metrics, MetricsOptions};
use super::response::SampledResponse;
use super::steady::{FinalValue, TailOptions};
use super::tables::{thesis_config, RowConfig, TableError, THESIS_STEP_TIME_S};
use crate::plant::Axis;
use crate::predict::predict;
use serde::Serialize;

/// A figure of chapter 5 and the configuration it shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureSpec {
    /// "5-1" .. "5-19".
    pub id: &'static str,
    /// The thesis's caption.
    pub caption: &'static str,
    /// The table whose row it illustrates.
    pub table: &'static str,
    /// VE spring k, N/m.
    pub k: f64,
    /// VE damper b, N·s/m.
    pub b: f64,
    /// Coupling Ke, N/m (from Table 4-x).
    pub ke: f64,
    /// Coupling be, N·s/m (from Table 4-x).
    pub be: f64,
}

const fn fig(
    id: &'static str,
    caption: &'static str,
    table: &'static str,
    k: f64,
    b: f64,
    ke: f64,
    be: f64,
) -> FigureSpec {
    FigureSpec {
        id,
        caption,
        table,
        k,
        b,
        ke,
        be,
    }
}

/// Figures 5-1..5-19 as captioned in the thesis. §5.2.1 says "k < 1 are plotted in
/// Figures 5-7 to 5-10": four figures for the six k of Table 5-2; the captions name
/// k = 0.5, 0.05, 0.01, 0.005 (no figure for k = 0.1 and 0.001).
#[rustfmt::skip]
pub const FIGURES: [FigureSpec; 19] = [
    fig("5-1", "The response of spring model with coefficient k = 1 N/m", "5-1", 1.0, 0.0, 1.0, 17.0),
    fig("5-2", "The response of spring model with coefficient k = 5 N/m", "5-1", 5.0, 0.0, 1.0, 17.0),
    fig("5-3", "The response of spring model with coefficient k = 10 N/m", "5-1", 10.0, 0.0, 1.0, 17.0),
    fig("5-4", "The response of spring model with coefficient k = 15 N/m", "5-1", 15.0, 0.0, 1.0, 17.0),
    fig("5-5", "The response of spring model with coefficient k = 20 N/m", "5-1", 20.0, 0.0, 1.0, 17.0),
    fig("5-6", "The response of spring model with coefficient k = 25 N/m", "5-1", 25.0, 0.0, 1.0, 17.0),
    fig("5-7", "The response of spring model with coefficient k = 0.5 N/m", "5-2", 0.5, 0.0, 1.0, 17.0),
    fig("5-8", "The response of spring model with coefficient k = 0.05 N/m", "5-2", 0.05, 0.0, 1.0, 17.0),
    fig("5-9", "The response of spring model with coefficient k = 0.01 N/m", "5-2", 0.01, 0.0, 176.0, 19.9),
    fig("5-10", "The response of spring model with coefficient k = 0.005 N/m", "5-2", 0.005, 0.0, 401.0, 23.8),
    fig("5-11", "The response of case I with k = 0.05 N/m and b = 0.05 N·sec/m", "5-3", 0.05, 0.05, 31.0, 8.9),
    fig("5-12", "The response of case I with k = 0.05 N/m and b = 1 N·sec/m", "5-3", 0.05, 1.0, 24.0, 6.6),
    fig("5-13", "The response of case I with k = 0.05 N/m and b = 30 N·sec/m", "5-3", 0.05, 30.0, 13.0, 0.1),
    fig("5-14", "The response of case II with k = 1 N/m and b = 0.05 N·sec/m", "5-4", 1.0, 0.05, 2.0, 14.0),
    fig("5-15", "The response of case II with k = 1 N/m and b = 1 N·sec/m", "5-4", 1.0, 1.0, 2.0, 6.8),
    fig("5-16", "The response of case II with k = 1 N/m and b = 30 N·sec/m", "5-4", 1.0, 30.0, 2.0, 0.2),
    fig("5-17", "The response of case III with k = 30 N/m and b = 0.05 N·sec/m", "5-5", 30.0, 0.05, 0.0, 15.3),
    fig("5-18", "The response of case III with k = 30 N/m and b = 1 N·sec/m", "5-5", 30.0, 1.0, 0.0, 5.5),
    fig("5-19", "The response of case III with k = 30 N/m and b = 30 N·sec/m", "5-5", 30.0, 30.0, 0.0, 0.2),
];

/// One plotted line.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Series {
    /// Legend name.
    pub name: String,
    /// Times on the thesis clock, s.
    pub t_s: Vec<f64>,
    /// Values, N.
    pub values: Vec<f64>,
}

/// The data of one figure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figure {
    /// "5-1" .. "5-19".
    pub id: &'static str,
    /// The thesis's caption.
    pub title: &'static str,
    /// x-axis label.
    pub x_label: &'static str,
    /// y-axis label.
    pub y_label: &'static str,
    /// Parameters.
    pub config: RowConfig,
    /// System 1 (C_1) and system 2 (C_2).
    pub series: Vec<Series>,
    /// How the time span was chosen.
    pub note: String,
}

/// The data of one figure.
pub fn figure(spec: &FigureSpec) -> Result<Figure, TableError> {
    let cfg = thesis_config(spec.k, spec.b, spec.ke, spec.be);
    let t = cfg.period_s;
    let pred = predict(&cfg, Axis::X)?;
    let ticks = horizon_ticks(&pred, t);
    let [c1, c2] = reflected_forces_n(&cfg, ticks)?;
    let resp = SampledResponse::uniform(0.0, t, c1.clone(), 0.0)
        .map_err(super::loop_response::LoopResponseError::from)?;
    let fv = pred.c1_steady_state.map_or(
        FinalValue::FromTail(TailOptions::default()),
        FinalValue::Known,
    );
    let ts2 = step_metrics(&resp, fv, &MetricsOptions::default())
        .ok()
        .and_then(|m| m.settling_2pct_s.ok());
    let (shown, note) = match ts2 {
        Some(ts) => {
            let span = (1.5 * ts).max(2.0);
            (
                ((span / t).round() as usize + 1).min(c1.len()),
                format!(
                    "shown to 1 s + max(2 s, 1.5·ts(2 %)) with ts(2 %) = {ts:.2} s after the step"
                ),
            )
        }
        None => (
            c1.len(),
            "ts(2 %) unavailable: the whole simulated record is shown".to_string(),
        ),
    };
    let pre = (THESIS_STEP_TIME_S / t).round() as usize;
    let times: Vec<f64> = (0..pre + shown).map(|i| i as f64 * t).collect();
    let line = |name: &str, c: &[f64]| Series {
        name: name.to_string(),
        t_s: times.clone(),
        values: std::iter::repeat_n(0.0, pre)
            .chain(c[..shown].iter().copied())
            .collect(),
    };
    Ok(Figure {
        id: spec.id,
        title: spec.caption,
        x_label: "time (s), step at 1 s",
        y_label: "reflected force (N)",
        config: RowConfig {
            k_n_per_m: spec.k,
            b_n_s_per_m: spec.b,
            ke_n_per_m: spec.ke,
            be_n_s_per_m: spec.be,
            ks: cfg.ks,
            period_s: t,
            delay_ticks: cfg.delays[0],
        },
        series: vec![
            line("system 1: C1, force reflected to user 1", &c1),
            line("system 2: C2, force reflected to user 2", &c2),
        ],
        note,
    })
}

/// The data of Figures 5-1..5-19, in order.
pub fn figures_5() -> Result<Vec<Figure>, TableError> {
    FIGURES.iter().map(figure).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transient::thesis_data::{TABLE_5_1, TABLE_5_2, TABLE_5_3, TABLE_5_4, TABLE_5_5};

    #[test]
    fn every_figure_is_a_printed_row() {
        for (i, f) in FIGURES.iter().enumerate() {
            assert_eq!(f.id, format!("5-{}", i + 1));
            let rows: &[_] = match f.table {
                "5-1" => &TABLE_5_1,
                "5-2" => &TABLE_5_2,
                "5-3" => &TABLE_5_3,
                "5-4" => &TABLE_5_4,
                _ => &TABLE_5_5,
            };
            let r = rows.iter().find(|r| r.k == f.k && r.b == f.b).unwrap();
            assert_eq!((r.ke, r.be), (f.ke, f.be), "{}", f.id);
        }
    }

    #[test]
    fn one_figure_span_follows_settling() {
        // Figure 5-3, k = 10: ts(2 %) = 0.21 s, so 2 s are shown after the 1 s lead-in.
        let f = figure(&FIGURES[2]).unwrap();
        let s = &f.series[0];
        assert!((s.t_s[s.t_s.len() - 1] - 3.0).abs() < 1e-9);
        assert!((s.values[105] - 1.213181).abs() < 1e-6);
        assert!(f.note.contains("ts(2 %) = 0.21"));
    }
}
