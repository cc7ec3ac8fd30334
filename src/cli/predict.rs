//! `hapticnet predict`.

use super::loop_args::{CouplingSource, LoopArgs, LoopParams};
use anyhow::Result;
use clap::Args;
use sim::predict::{predict, Prediction};

/// Arguments of `predict`.
#[derive(Debug, Args)]
pub struct PredictArgs {
    #[command(flatten)]
    pub loop_args: LoopArgs,
    #[command(flatten)]
    pub delay_args: super::delay_args::DelayArgs,
    /// Print one JSON object instead of a summary (with --axes: an array, one per
    /// active axis, each with its own plant, as `run --axes`, the stability guard
    /// and `check` judge them).
    #[arg(long)]
    pub json: bool,
}

/// The axes to predict: with `--axes` every active axis, each with its own plant (a
/// plant name that fixes an axis names the family by its x member, as in `run`);
/// else the one `--axis` or the plant picks.
fn axes_to_predict(
    a: &PredictArgs,
    cfg: &sim::netloop::LoopConfig,
) -> Result<Vec<sim::plant::Axis>> {
    use sim::plant::Axis;
    if a.loop_args.plant_loop.axes.is_none() {
        return Ok(vec![a.delay_args.axis_for(&cfg.plants[0])?]);
    }
    anyhow::ensure!(
        a.delay_args.axis.is_none(),
        "--axes cannot be used with --axis: --axes predicts every active axis, --axis one"
    );
    if let Some(f) = super::delay_args::fixed_axis(&cfg.plants[0]) {
        anyhow::ensure!(
            f == Axis::X,
            "--plant {} is the {}-axis plant; with --axes name the family by its x plant \
             (as `run --axes` does), or predict that axis alone with --axis {}",
            cfg.plants[0].name(),
            f.suffix(),
            f.suffix()
        );
    }
    Ok(Axis::ALL
        .into_iter()
        .filter(|x| cfg.axes[x.index()])
        .collect())
}

/// The JSON document `predict --json` prints.
#[derive(serde::Serialize)]
struct PredictJson<'a> {
    char_poly: &'a [f64],
    normalisation: &'a str,
    roots: &'a [[f64; 2]],
    max_root_modulus: f64,
    verdict: sim::stability::Verdict,
    roots_verdict: sim::stability::Verdict,
    axis: &'static str,
    decided_by: sim::stability::Method,
    decision: &'a sim::stability::Decision,
    rho_certified: Option<[f64; 2]>,
    jury_table_verdict: sim::stability::Verdict,
    jury_table: &'a [Vec<f64>],
    dominant_pole: &'a sim::predict::DominantPole,
    c1_steady_state: Option<f64>,
    jury_reason: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    scheme_note: Option<&'a str>,
}

/// Runs `predict`.
pub fn run(a: &PredictArgs) -> Result<std::process::ExitCode> {
    let l = a.loop_args.resolve()?;
    if let (CouplingSource::Designed(note), false) = (&l.coupling_source, a.json) {
        println!("{note}");
    }
    let mut cfg = l.to_config()?;
    a.delay_args.apply(&mut cfg)?;
    let axes = axes_to_predict(a, &cfg)?;
    let mut docs = Vec::new();
    for (k, &axis) in axes.iter().enumerate() {
        let p = predict(&cfg, axis)?;
        if a.json {
            docs.push(json_of(&p, axis)?);
        } else {
            if k > 0 {
                println!();
            }
            print_summary(&l, &p);
        }
    }
    if a.json {
        let out = match (&a.loop_args.plant_loop.axes, docs.len()) {
            (None, 1) => docs.remove(0),
            _ => serde_json::Value::Array(docs),
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// The `--json` document of one axis's prediction.
fn json_of(p: &Prediction, axis: sim::plant::Axis) -> Result<serde_json::Value> {
    {
        let j = PredictJson {
            char_poly: &p.char_poly,
            normalisation: &p.normalisation,
            roots: &p.roots,
            max_root_modulus: p.max_root_modulus,
            verdict: p.verdict,
            roots_verdict: p.roots_verdict,
            axis: axis.suffix(),
            decided_by: p.decision.method,
            decision: &p.decision,
            rho_certified: p.rho_certified,
            jury_table_verdict: p.jury.verdict,
            jury_table: &p.jury.rows,
            dominant_pole: &p.dominant_pole,
            c1_steady_state: p.c1_steady_state,
            jury_reason: p.jury.reason.as_deref(),
            scheme_note: p.scheme_note.as_deref(),
        };
        Ok(serde_json::to_value(&j)?)
    }
}

/// A short readable summary of a prediction.
pub fn print_summary(l: &LoopParams, p: &Prediction) {
    println!(
        "plant {} (axis {})  T = {} s  d = {}  Ks = {}  k = {} N/m  b = {} N·s/m  Ke = {} N/m  be = {} N·s/m",
        l.plant, p.axis.suffix(), l.period, l.delay, l.ks, l.k, l.b, l.ke, l.be
    );
    if let Some(note) = &p.scheme_note {
        println!("scheme: {note}");
    }
    let poly: Vec<String> = p.char_poly.iter().map(|c| format!("{c:+.10e}")).collect();
    println!(
        "D(z) coefficients (descending, leading 2): [{}]",
        poly.join(", ")
    );
    println!(
        "verdict: {}   (roots say: {})   max |root| = {:.8}",
        p.verdict, p.roots_verdict, p.max_root_modulus
    );
    println!(
        "decided by: {} ({}){}",
        match p.decision.method {
            sim::stability::Method::JuryF64 => "the f64 Jury table, every comparison certified",
            sim::stability::Method::JuryF64Scaled =>
                "the f64 Jury table of P((1 -/+ tol) z), every comparison certified",
            sim::stability::Method::Winding => "the certified winding count",
        },
        p.decision.reason,
        match p.rho_certified {
            Some([lo, hi]) => format!("; certified {lo:.8} <= rho < {hi:.8}"),
            None => String::new(),
        }
    );
    if p.jury.verdict != p.verdict {
        println!(
            "the plain f64 Jury table says {} ({}): its rows lose their accuracy at degree {}, so it does not decide here",
            p.jury.verdict,
            p.jury.reason.as_deref().unwrap_or(""),
            p.char_poly.len().saturating_sub(1)
        );
    } else if let Some(r) = &p.jury.reason {
        println!("jury: {r}");
    }
    let dp = &p.dominant_pole;
    println!(
        "dominant pole {:.8} {:+.8}i: {:.4} rad/s, time constant {:.4} s ({})",
        dp.re,
        dp.im,
        dp.freq_rad_s,
        dp.time_constant_s,
        if dp.modulus < 1.0 { "decay" } else { "growth" }
    );
    match p.c1_steady_state {
        Some(c) => println!("steady state C1 = {c:.6} N"),
        None => println!("steady state C1: undefined (not a stable step response)"),
    }
}
