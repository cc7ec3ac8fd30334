//! The sweep grid: from a TOML file or from flags, expanded into one spec per run.

use anyhow::{bail, Context, Result};
use serde::Deserialize;

/// A numeric axis: a list of values or an inclusive range.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Axis {
    /// Explicit values.
    List(Vec<f64>),
    /// `from`, `from + step`, … up to `to` (inclusive, within 1e-9 of a step).
    Range {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// Step (> 0).
        step: f64,
    },
}

impl Axis {
    /// Parses a flag: `A,B,C` or `FROM:TO:STEP`.
    pub fn parse(s: &str) -> Result<Axis> {
        let num = |t: &str| -> Result<f64> {
            let v: f64 = t
                .trim()
                .parse()
                .with_context(|| format!("bad number '{t}' in '{s}'"))?;
            anyhow::ensure!(v.is_finite(), "'{t}' is not finite");
            Ok(v)
        };
        if s.contains(':') {
            let p: Vec<&str> = s.split(':').collect();
            anyhow::ensure!(p.len() == 3, "range '{s}': expected FROM:TO:STEP");
            Ok(Axis::Range {
                from: num(p[0])?,
                to: num(p[1])?,
                step: num(p[2])?,
            })
        } else {
            Ok(Axis::List(s.split(',').map(num).collect::<Result<_>>()?))
        }
    }

    /// The values, rounded to 1e-9 so that 11.6 + 16·0.2 prints as 14.8.
    pub fn values(&self) -> Result<Vec<f64>> {
        let r = |x: f64| (x * 1e9).round() / 1e9;
        Ok(match self {
            Axis::List(v) => {
                anyhow::ensure!(!v.is_empty(), "empty list");
                v.iter().map(|x| r(*x)).collect()
            }
            Axis::Range { from, to, step } => {
                anyhow::ensure!(*step > 0.0 && step.is_finite(), "range step must be > 0");
                anyhow::ensure!(to >= from, "range end {to} is below its start {from}");
                let n = ((to - from) / step + 1e-9).floor() as usize;
                anyhow::ensure!(n < 100_000, "range has more than 100 000 values");
                (0..=n).map(|i| r(from + i as f64 * step)).collect()
            }
        })
    }
}

/// A sweep as written in a TOML file (every key optional; flags fill the rest).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// lockstep or realtime.
    pub mode: Option<String>,
    /// Period T, s.
    pub period: Option<f64>,
    /// Plant name.
    pub plant: Option<String>,
    /// Run length in s of simulated time, or "auto".
    pub duration: Option<toml::Value>,
    /// VE spring k values, N/m.
    pub k: Option<Axis>,
    /// VE damper b values, N·s/m.
    pub b: Option<Axis>,
    /// Coupling Ke values, N/m.
    pub ke: Option<Axis>,
    /// Coupling be values, N·s/m.
    pub be: Option<Axis>,
    /// Delays d, ticks.
    pub delay: Option<Axis>,
    /// Tick-domain jitter specs (e.g. "uniform:2"); "none" for none.
    pub tick_jitter: Option<Vec<String>>,
    /// Playout delay D, ticks (applies to every jittered run).
    pub playout: Option<u32>,
    /// netem specs for both clients' uplinks ("" for none).
    pub netem_up: Option<Vec<String>>,
    /// netem specs for both clients' downlinks ("" for none).
    pub netem_down: Option<Vec<String>>,
    /// Parallel runs.
    pub jobs: Option<usize>,
}

/// One run of the sweep.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSpec {
    /// Index in the sweep.
    pub index: usize,
    /// lockstep or realtime.
    pub mode: String,
    /// Period T, s.
    pub period: f64,
    /// Plant name.
    pub plant: String,
    /// Simulated run length, s.
    pub duration: f64,
    /// VE spring, N/m.
    pub k: f64,
    /// VE damper, N·s/m.
    pub b: f64,
    /// Coupling spring, N/m.
    pub ke: f64,
    /// Coupling damper, N·s/m.
    pub be: f64,
    /// Delay d, ticks.
    pub delay: u32,
    /// Tick-domain jitter spec, if any.
    pub tick_jitter: Option<String>,
    /// Playout delay, ticks.
    pub playout: Option<u32>,
    /// netem spec of the uplinks, if any.
    pub netem_up: Option<String>,
    /// netem spec of the downlinks, if any.
    pub netem_down: Option<String>,
}

impl RunSpec {
    /// The `hapticnet run` flags of this run (without `--out`).
    pub fn flags(&self) -> Vec<String> {
        // Sweeps cross the boundary on purpose: every run may be unstable, and the
        // passivity observer records without stopping (a stop at -1 J would cut a
        // slowly diverging run short of a decision; the 8.5 N clamp and the
        // clamped-run stop still apply).
        let mut f = vec![
            "--allow-unstable".to_string(),
            "--po-threshold=inf".to_string(),
            format!("--mode={}", self.mode),
            format!("--period={}", self.period),
            format!("--plant={}", self.plant),
            format!("--duration={}", self.duration),
            format!("--k={}", self.k),
            format!("--b={}", self.b),
            format!("--ke={}", self.ke),
            format!("--be={}", self.be),
            format!("--delay={}", self.delay),
        ];
        if let Some(j) = &self.tick_jitter {
            f.push(format!("--tick-jitter={j}"));
            f.push(format!("--jitter-seed={}", self.index + 1));
        }
        if let Some(p) = self.playout {
            f.push(format!("--playout={p}"));
        }
        if let Some(n) = &self.netem_up {
            f.push(format!("--netem-up={n}"));
        }
        if let Some(n) = &self.netem_down {
            f.push(format!("--netem-down={n}"));
        }
        f.push(format!("--netem-seed={}", 1000 + self.index));
        f
    }

    /// The loop config of this run (for the prediction).
    pub fn loop_config(&self) -> Result<sim::netloop::LoopConfig> {
        let c = sim::netloop::LoopConfig::symmetric(
            sim::plant::PlantSpec::parse(&self.plant).context("plant")?,
            self.period,
            self.delay as usize,
            self.ke,
            self.be,
            self.k,
            self.b,
            1.0,
        );
        c.validate()?;
        Ok(c)
    }
}

fn opt_list(v: &Option<Vec<String>>, none: &str) -> Vec<Option<String>> {
    match v {
        None => vec![None],
        Some(l) if l.is_empty() => vec![None],
        Some(l) => l
            .iter()
            .map(|s| (s != none && !s.is_empty()).then(|| s.clone()))
            .collect(),
    }
}

/// Expands a sweep into runs (durations resolved by `duration_of`).
pub fn expand(
    f: &SweepFile,
    duration_of: &dyn Fn(&RunSpec) -> Result<f64>,
) -> Result<Vec<RunSpec>> {
    let mode = f.mode.clone().unwrap_or_else(|| "lockstep".into());
    if mode != "lockstep" && mode != "realtime" {
        bail!("mode: expected lockstep or realtime, got '{mode}'");
    }
    // A sweep's defaults are the thesis preset's loop (the thesis's stability
    // boundaries are what a sweep studies), T = 1 ms in real time; the values are the
    // shared ones of `loop_args::defaults`.
    use crate::cli::loop_args::defaults as dflt;
    let period = f.period.unwrap_or(if mode == "lockstep" {
        dflt::THESIS_PERIOD_S
    } else {
        dflt::PERIOD_S
    });
    let plant = f.plant.clone().unwrap_or_else(|| dflt::PLANT.into());
    let vals = |a: &Option<Axis>, def: f64, name: &str| -> Result<Vec<f64>> {
        match a {
            None => Ok(vec![def]),
            Some(a) => a.values().with_context(|| name.to_string()),
        }
    };
    let ks = vals(&f.k, dflt::K_N_PER_M, "k")?;
    let bs = vals(&f.b, dflt::B_NS_PER_M, "b")?;
    let kes = vals(&f.ke, dflt::THESIS_KE_N_PER_M, "ke")?;
    let bes = vals(&f.be, dflt::THESIS_BE_NS_PER_M, "be")?;
    let ds = vals(&f.delay, dflt::DELAY_TICKS as f64, "delay")?;
    let jits = opt_list(&f.tick_jitter, "none");
    let ups = opt_list(&f.netem_up, "");
    let downs = opt_list(&f.netem_down, "");
    // The grid's size before it is built: a file with 10^10 runs used to be expanded
    // first (and hang) and only then refused.
    let total = [
        ds.len(),
        ks.len(),
        bs.len(),
        kes.len(),
        bes.len(),
        jits.len(),
        ups.len(),
        downs.len(),
    ]
    .iter()
    .try_fold(1usize, |acc, &n| acc.checked_mul(n))
    .filter(|&n| n <= MAX_SWEEP_RUNS);
    anyhow::ensure!(
        total.is_some(),
        "the sweep grid has more than {MAX_SWEEP_RUNS} runs ({} delays x {} k x {} b x {} Ke x {} be x {} jitters x {} x {} netem specs)",
        ds.len(),
        ks.len(),
        bs.len(),
        kes.len(),
        bes.len(),
        jits.len(),
        ups.len(),
        downs.len()
    );
    let mut runs = Vec::new();
    for &d in &ds {
        anyhow::ensure!(d >= 1.0 && d.fract() == 0.0, "delay {d}: whole ticks >= 1");
        for &k in &ks {
            for &b in &bs {
                for &ke in &kes {
                    for &be in &bes {
                        for j in &jits {
                            for u in &ups {
                                for dn in &downs {
                                    let mut r = RunSpec {
                                        index: runs.len(),
                                        mode: mode.clone(),
                                        period,
                                        plant: plant.clone(),
                                        duration: 0.0,
                                        k,
                                        b,
                                        ke,
                                        be,
                                        delay: d as u32,
                                        tick_jitter: j.clone(),
                                        playout: j.as_ref().and(f.playout),
                                        netem_up: u.clone(),
                                        netem_down: dn.clone(),
                                    };
                                    r.duration = duration_of(&r)?;
                                    runs.push(r);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(runs)
}

/// Most runs in one sweep (checked before the grid is expanded).
pub const MAX_SWEEP_RUNS: usize = 10_000;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_and_expand() {
        assert_eq!(
            Axis::parse("1,2,3").unwrap().values().unwrap(),
            vec![1.0, 2.0, 3.0]
        );
        let r = Axis::parse("11.6:15.6:0.2").unwrap().values().unwrap();
        assert_eq!(r.len(), 21);
        assert_eq!(r[16], 14.8);
        assert!(Axis::parse("1:2").is_err());
        assert!(Axis::parse("3:1:1").unwrap().values().is_err());
        let f: SweepFile = toml::from_str(
            "k = [30]\nbe = { from = 12.0, to = 13.0, step = 0.5 }\ndelay = [1, 2]\n",
        )
        .unwrap();
        let runs = expand(&f, &|_| Ok(60.0)).unwrap();
        assert_eq!(runs.len(), 6);
        // 10^10 runs: refused before anything is expanded, naming the limit.
        let huge = SweepFile {
            k: Some(Axis::parse("0:99999:1").unwrap()),
            ke: Some(Axis::parse("0:99999:1").unwrap()),
            ..Default::default()
        };
        let e = expand(&huge, &|_| Ok(1.0)).unwrap_err().to_string();
        assert!(e.contains("more than 10000 runs"), "{e}");
        // At the limit: accepted.
        let edge = SweepFile {
            k: Some(Axis::parse("0:99:1").unwrap()),
            ke: Some(Axis::parse("0:99:1").unwrap()),
            ..Default::default()
        };
        assert_eq!(expand(&edge, &|_| Ok(1.0)).unwrap().len(), MAX_SWEEP_RUNS);
        assert_eq!(runs[5].be, 13.0);
        assert_eq!(runs[5].delay, 2);
        assert!(toml::from_str::<SweepFile>("bogus = 1").is_err());
    }
}
