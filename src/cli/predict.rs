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
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    pub json: bool,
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
}

/// Runs `predict`.
pub fn run(a: &PredictArgs) -> Result<std::process::ExitCode> {
    let l = a.loop_args.resolve()?;
    if let (CouplingSource::Designed(note), false) = (&l.coupling_source, a.json) {
        println!("{note}");
    }
    let mut cfg = l.to_config()?;
    a.delay_args.apply(&mut cfg)?;
    let axis = a.delay_args.axis_for(&cfg.plants[0])?;
    let p = predict(&cfg, axis)?;
    if a.json {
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
        };
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        print_summary(&l, &p);
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// A short readable summary of a prediction.
pub fn print_summary(l: &LoopParams, p: &Prediction) {
    println!(
        "plant {} (axis {})  T = {} s  d = {}  Ks = {}  k = {} N/m  b = {} N·s/m  Ke = {} N/m  be = {} N·s/m",
        l.plant, p.axis.suffix(), l.period, l.delay, l.ks, l.k, l.b, l.ke, l.be
    );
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
