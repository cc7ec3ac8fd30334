//! The sweep grid: from a TOML file or from flags, expanded into one spec per run.

use anyhow::{bail, Context, Result};
use serde::Deserialize;
use sim::netloop::scheme::{Scheme, DEFAULT_TDPA_ALPHA_MAX_NS_PER_M, DEFAULT_WAVE_B_NS_PER_M};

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
    /// Plant name, or a list of plant names (an axis).
    pub plant: Option<StrList>,
    /// Human force profiles, each `P1/P2` (user 1's, user 2's; e.g.
    /// `step:1@300/step:-1@300`): an axis.
    pub profile: Option<Vec<String>>,
    /// Repeats of every cell (default 1).
    pub repeat: Option<u32>,
    /// Seeds of the impairment (netem and tick jitter): an axis. Without it every run
    /// gets seeds of its own (netem 1000 + index, jitter index + 1).
    pub seed: Option<Axis>,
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
    /// Force-path uplink delays `[u1, u2]`, ticks (lockstep; every run). As
    /// `run --uplink-ticks`.
    pub uplink_ticks: Option<[usize; 2]>,
    /// Force-path downlink delays `[w1, w2]`, ticks (lockstep; every run). As
    /// `run --downlink-ticks`.
    pub downlink_ticks: Option<[usize; 2]>,
    /// netem specs for both clients' uplinks ("" for none).
    pub netem_up: Option<Vec<String>>,
    /// netem specs for both clients' downlinks ("" for none).
    pub netem_down: Option<Vec<String>>,
    /// Parallel runs.
    pub jobs: Option<usize>,
    /// `all` or `summary` (see `sweep --keep`).
    pub keep: Option<String>,
    /// Cross-path schemes to compare (`raw`, `wave`, `tdpa`): an axis, and every run
    /// gets the transparency measures (`sweep --compare`).
    pub compare: Option<Vec<String>>,
    /// Wave impedance b of the wave runs, N·s/m.
    pub wave_b: Option<f64>,
    /// Upper bound of the TDPA controller's damper α of the TDPA runs, N·s/m.
    pub tdpa_alpha_max: Option<f64>,
    /// The TDPA runs' controller (`bounded`, the default, or `instant`).
    pub tdpa_controller: Option<String>,
}

/// One string or a list of strings (a TOML key that may be an axis).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum StrList {
    /// One value.
    One(String),
    /// Several values.
    Many(Vec<String>),
}

impl StrList {
    /// The values.
    pub fn values(&self) -> Vec<String> {
        match self {
            StrList::One(s) => vec![s.clone()],
            StrList::Many(v) => v.clone(),
        }
    }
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
    /// Force-path uplink delays `[u1, u2]`, ticks (lockstep).
    pub uplink_ticks: [usize; 2],
    /// Force-path downlink delays `[w1, w2]`, ticks (lockstep).
    pub downlink_ticks: [usize; 2],
    /// User 1's human force profile, if not `run`'s default.
    pub profile1: Option<String>,
    /// User 2's human force profile, if not `run`'s default.
    pub profile2: Option<String>,
    /// Repeat number within its cell, from 0.
    pub repeat: u32,
    /// Seed of the seed axis, if the sweep has one.
    pub seed: Option<u64>,
    /// The cross-path scheme (raw unless the sweep compares schemes; not written to
    /// `sweep.json` when raw, so a sweep without `--compare` writes what it did).
    #[serde(skip_serializing_if = "is_raw")]
    pub scheme: Scheme,
}

fn is_raw(s: &Scheme) -> bool {
    *s == Scheme::Raw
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
            f.push(format!("--jitter-seed={}", self.jitter_seed()));
        }
        if let Some(p) = &self.profile1 {
            f.push(format!("--profile1={p}"));
        }
        if let Some(p) = &self.profile2 {
            f.push(format!("--profile2={p}"));
        }
        if let Some(p) = self.playout {
            f.push(format!("--playout={p}"));
        }
        if let Some(n) = &self.netem_up {
            f.push(format!("--netem-up={n}"));
        }
        for (name, [a, b]) in [
            ("--uplink-ticks", self.uplink_ticks),
            ("--downlink-ticks", self.downlink_ticks),
        ] {
            if [a, b] != [0, 0] {
                f.push(format!("{name}={a},{b}"));
            }
        }
        if let Some(n) = &self.netem_down {
            f.push(format!("--netem-down={n}"));
        }
        f.push(format!("--netem-seed={}", self.netem_seed()));
        f.extend(crate::cli::scheme_args::scheme_flags(&self.scheme));
        f
    }

    /// The `hapticnet run` flags of this run for where the sweep sends it: the loop
    /// flags ([`RunSpec::flags`]) when each run spawns its server, the client-side
    /// ones against an external server; `--via-proxy` when asked.
    pub fn flags_for(&self, t: &super::external::Target) -> Vec<String> {
        let mut f = match &t.server {
            Some(e) => super::external::client_flags(self, e),
            None => self.flags(),
        };
        if t.via_proxy {
            f.push("--via-proxy".to_string());
        }
        f
    }

    /// The seed of the seed axis for this repeat: `seed + 1 000 000 · repeat`, so that
    /// the repeats of one seed never reuse another seed of a plausible axis.
    fn axis_seed(&self) -> Option<u64> {
        self.seed
            .map(|s| s.wrapping_add(1_000_000 * u64::from(self.repeat)))
    }

    /// The tick-jitter seed `run` gets.
    pub fn jitter_seed(&self) -> u64 {
        self.axis_seed().unwrap_or(self.index as u64 + 1)
    }

    /// The netem base seed `run` gets (user u draws from seed + u).
    pub fn netem_seed(&self) -> u64 {
        self.axis_seed().unwrap_or(1000 + self.index as u64)
    }

    /// Refuses a run that `run` would refuse, before any run of the grid starts: the
    /// flags are parsed by `run`'s own argument parser and validated by
    /// [`crate::cli::run::validate`] (loop, session, netem specs, force path).
    pub fn validate(&self, t: &super::external::Target) -> Result<()> {
        use clap::Parser;
        let argv = ["hapticnet".to_string(), "run".to_string()]
            .into_iter()
            .chain(self.flags_for(t))
            .chain(["--out".to_string(), "unused".to_string()]);
        let cli = crate::cli::Cli::try_parse_from(argv)
            .map_err(|e| anyhow::anyhow!("{}", e.to_string().trim()))?;
        match cli.cmd {
            crate::cli::Cmd::Run(a) => crate::cli::run::validate(&a),
            _ => bail!("internal: not a run command line"),
        }
    }

    /// The prediction's loop: the nominal loop at its effective delays, with the
    /// force path the netem specs make (as `run` predicts it before the run).
    pub fn prediction_config(&self) -> Result<sim::netloop::LoopConfig> {
        let mut c = self.loop_config()?;
        if let Some(j) = &self.tick_jitter {
            c.jitter = Some(sim::netloop::jitter::TickJitter {
                dist: sim::netloop::jitter::JitterDist::parse(j)?,
                seed: self.jitter_seed(),
                policy: match self.playout {
                    None => sim::netloop::jitter::JitterPolicy::HoldLast,
                    Some(d) => sim::netloop::jitter::JitterPolicy::Playout { delay_ticks: d },
                },
            });
        }
        let mut c = c.prediction_config();
        c.uplink = self.uplink_ticks;
        c.downlink = self.downlink_ticks;
        let fp = crate::cli::netem_delay::from_netem(
            [[self.netem_up.as_deref(), self.netem_down.as_deref()]; 2],
            self.period,
        )?;
        if let Some(fp) = fp {
            c.uplink = fp.uplink;
            c.downlink = fp.downlink;
            c.validate()?;
        }
        Ok(c)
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
        let mut c = c;
        c.uplink = self.uplink_ticks;
        c.downlink = self.downlink_ticks;
        c.scheme = self.scheme;
        c.validate()?;
        Ok(c)
    }
}

/// A string axis: `none` or an empty entry is "not set".
fn opt_list(v: &Option<Vec<String>>) -> Vec<Option<String>> {
    match v {
        None => vec![None],
        Some(l) if l.is_empty() => vec![None],
        Some(l) => l
            .iter()
            .map(|s| s.trim())
            .map(|s| (s != "none" && !s.is_empty()).then(|| s.to_string()))
            .collect(),
    }
}

/// The profile axis: `P1/P2` pairs (None: `run`'s defaults).
fn profile_list(v: &Option<Vec<String>>) -> Result<Vec<Option<(String, String)>>> {
    opt_list(v)
        .into_iter()
        .map(|p| {
            p.map(|p| {
                let (a, b) = p.split_once('/').with_context(|| {
                    format!("profile '{p}': expected P1/P2 (user 1's, user 2's profile)")
                })?;
                Ok((a.trim().to_string(), b.trim().to_string()))
            })
            .transpose()
        })
        .collect()
}

/// The schemes of a sweep: `compare`'s, each once, in the order given (raw alone
/// without it). An unknown name, a repeated one, or a scheme parameter with no run
/// of its scheme is refused.
pub fn schemes(f: &SweepFile) -> Result<Vec<Scheme>> {
    let Some(names) = &f.compare else {
        anyhow::ensure!(
            f.wave_b.is_none() && f.tdpa_alpha_max.is_none() && f.tdpa_controller.is_none(),
            "--wave-b, --tdpa-alpha-max and --tdpa-controller are parameters of --compare's wave and tdpa runs"
        );
        return Ok(vec![Scheme::Raw]);
    };
    anyhow::ensure!(
        !names.is_empty(),
        "--compare: an empty list (raw, wave, tdpa)"
    );
    let controller = crate::cli::scheme_args::tdpa_controller(f.tdpa_controller.as_deref())?;
    let mut out: Vec<Scheme> = Vec::new();
    for n in names {
        let s = Scheme::parse(
            n.trim(),
            f.wave_b.unwrap_or(DEFAULT_WAVE_B_NS_PER_M),
            f.tdpa_alpha_max.unwrap_or(DEFAULT_TDPA_ALPHA_MAX_NS_PER_M),
            controller,
        )
        .with_context(|| format!("--compare {}", names.join(",")))?;
        anyhow::ensure!(
            out.iter().all(|o| o.name() != s.name()),
            "--compare {}: {} is listed twice",
            names.join(","),
            s.name()
        );
        s.validate([1, 1], [1, 1], None)
            .with_context(|| format!("--compare: {}", s.describe()))?;
        out.push(s);
    }
    let has = |name: &str| out.iter().any(|s| s.name() == name);
    anyhow::ensure!(
        f.wave_b.is_none() || has("wave"),
        "--wave-b is a parameter of the wave runs, and --compare has no wave"
    );
    anyhow::ensure!(
        (f.tdpa_alpha_max.is_none() && f.tdpa_controller.is_none()) || has("tdpa"),
        "--tdpa-alpha-max and --tdpa-controller are parameters of the tdpa runs, and --compare has no tdpa"
    );
    Ok(out)
}

/// Expands a sweep into runs (durations resolved by `duration_of`). Order: delay,
/// k, b, Ke, be, jitter, netem up, netem down, plant, profile, seed, repeat, scheme
/// (the last varies fastest: the schemes of one cell run one after the other).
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
    let plants = f
        .plant
        .as_ref()
        .map_or_else(|| vec![dflt::PLANT.to_string()], StrList::values);
    anyhow::ensure!(!plants.is_empty(), "plant: empty list");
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
    let jits = opt_list(&f.tick_jitter);
    let ups = opt_list(&f.netem_up);
    let downs = opt_list(&f.netem_down);
    let profiles = profile_list(&f.profile)?;
    let seeds: Vec<Option<u64>> = match &f.seed {
        None => vec![None],
        Some(a) => a
            .values()
            .context("seed")?
            .into_iter()
            .map(|v| {
                anyhow::ensure!(
                    v >= 0.0 && v.fract() == 0.0,
                    "seed {v}: a whole number >= 0"
                );
                Ok(Some(v as u64))
            })
            .collect::<Result<_>>()?,
    };
    let repeat = f.repeat.unwrap_or(1);
    anyhow::ensure!(repeat >= 1, "repeat must be >= 1");
    let scheme_list = schemes(f)?;
    // The grid's size before it is built: a file with 10^10 runs used to be expanded
    // first (and hang) and only then refused.
    let sizes = [
        ("delays", ds.len()),
        ("k", ks.len()),
        ("b", bs.len()),
        ("Ke", kes.len()),
        ("be", bes.len()),
        ("jitters", jits.len()),
        ("netem up", ups.len()),
        ("netem down", downs.len()),
        ("plants", plants.len()),
        ("profiles", profiles.len()),
        ("seeds", seeds.len()),
        ("repeats", repeat as usize),
        ("schemes", scheme_list.len()),
    ];
    let total = sizes
        .iter()
        .try_fold(1usize, |acc, &(_, n)| acc.checked_mul(n))
        .filter(|&n| n <= MAX_SWEEP_RUNS);
    anyhow::ensure!(
        total.is_some(),
        "the sweep grid has more than {MAX_SWEEP_RUNS} runs ({})",
        sizes
            .iter()
            .map(|(n, k)| format!("{k} {n}"))
            .collect::<Vec<_>>()
            .join(" x ")
    );
    for &d in &ds {
        anyhow::ensure!(d >= 1.0 && d.fract() == 0.0, "delay {d}: whole ticks >= 1");
    }
    let force_path = crate::cli::force_path_args::ForcePathArgs {
        uplink_ticks: f.uplink_ticks,
        downlink_ticks: f.downlink_ticks,
    };
    force_path.check_mode(&mode)?;
    let mut runs = Vec::new();
    // Odometer over the axes (the last index varies fastest).
    let dims: Vec<usize> = sizes.iter().map(|(_, n)| *n).collect();
    let mut ix = vec![0usize; dims.len()];
    loop {
        let j = &jits[ix[5]];
        let prof = &profiles[ix[9]];
        let mut r = RunSpec {
            index: runs.len(),
            mode: mode.clone(),
            period,
            plant: plants[ix[8]].clone(),
            duration: 0.0,
            k: ks[ix[1]],
            b: bs[ix[2]],
            ke: kes[ix[3]],
            be: bes[ix[4]],
            delay: ds[ix[0]] as u32,
            tick_jitter: j.clone(),
            playout: j.as_ref().and(f.playout),
            netem_up: ups[ix[6]].clone(),
            netem_down: downs[ix[7]].clone(),
            uplink_ticks: f.uplink_ticks.unwrap_or([0, 0]),
            downlink_ticks: f.downlink_ticks.unwrap_or([0, 0]),
            profile1: prof.as_ref().map(|p| p.0.clone()),
            profile2: prof.as_ref().map(|p| p.1.clone()),
            repeat: ix[11] as u32,
            seed: seeds[ix[10]],
            scheme: scheme_list[ix[12]],
        };
        // Without --wave-b each cell's wave impedance is matched to its own be.
        if let (Scheme::Wave { .. }, None) = (r.scheme, f.wave_b) {
            r.scheme = Scheme::Wave {
                b_ns_per_m: sim::netloop::scheme::matched_wave_b(r.be),
            };
        }
        r.duration = duration_of(&r)
            .with_context(|| format!("run {:04} of the grid ({})", r.index, r.flags().join(" ")))?;
        runs.push(r);
        let mut a = dims.len();
        loop {
            if a == 0 {
                return Ok(runs);
            }
            a -= 1;
            ix[a] += 1;
            if ix[a] < dims[a] {
                break;
            }
            ix[a] = 0;
        }
    }
}

/// Validates every run of a grid before the first one starts; the error names the
/// first refused run and its flags.
pub fn validate_all(runs: &[RunSpec], t: &super::external::Target) -> Result<()> {
    for r in runs {
        r.validate(t).with_context(|| {
            format!(
                "run {:04} of the grid would be refused ({})",
                r.index,
                r.flags_for(t).join(" ")
            )
        })?;
    }
    Ok(())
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

    /// `compare` is the fastest axis, carries the scheme parameters into every run's
    /// flags and prediction, and refuses what it cannot run.
    #[test]
    fn the_compare_axis_expands_fastest_and_refuses_bad_lists() {
        let f = SweepFile {
            delay: Some(Axis::List(vec![1.0, 30.0])),
            compare: Some(vec!["raw".into(), "wave".into(), "tdpa".into()]),
            wave_b: Some(20.0),
            ..SweepFile::default()
        };
        let runs = expand(&f, &|_| Ok(1.0)).unwrap();
        let got: Vec<(&str, u32)> = runs.iter().map(|r| (r.scheme.name(), r.delay)).collect();
        assert_eq!(
            got,
            [
                ("raw", 1),
                ("wave", 1),
                ("tdpa", 1),
                ("raw", 30),
                ("wave", 30),
                ("tdpa", 30)
            ]
        );
        assert_eq!(runs[1].scheme, Scheme::Wave { b_ns_per_m: 20.0 });
        assert!(runs[1].flags().contains(&"--wave-b=20".to_string()));
        assert!(!runs[0].flags().iter().any(|f| f.starts_with("--scheme")));
        assert_eq!(
            runs[4].prediction_config().unwrap().scheme,
            Scheme::Wave { b_ns_per_m: 20.0 }
        );
        // Without --wave-b each cell's wave impedance is its own be (and a given
        // --wave-b is kept, above).
        let f = SweepFile {
            be: Some(Axis::List(vec![6.5, 33.0])),
            compare: Some(vec!["raw".into(), "wave".into()]),
            ..SweepFile::default()
        };
        let runs = expand(&f, &|_| Ok(1.0)).unwrap();
        let waves: Vec<(f64, Scheme)> = runs
            .iter()
            .filter(|r| r.scheme.name() == "wave")
            .map(|r| (r.be, r.scheme))
            .collect();
        assert_eq!(
            waves,
            [
                (6.5, Scheme::Wave { b_ns_per_m: 6.5 }),
                (33.0, Scheme::Wave { b_ns_per_m: 33.0 })
            ]
        );
        // Without compare: raw only, as before.
        let plain = expand(&SweepFile::default(), &|_| Ok(1.0)).unwrap();
        assert_eq!(plain.len(), 1);
        assert_eq!(plain[0].scheme, Scheme::Raw);
        for (list, wave_b, alpha, needle) in [
            (Some(vec!["raw", "foo"]), None, None, "unknown scheme"),
            (Some(vec!["wave", "wave"]), None, None, "listed twice"),
            (Some(vec![]), None, None, "empty list"),
            (Some(vec!["raw"]), Some(20.0), None, "has no wave"),
            (Some(vec!["raw", "wave"]), None, Some(10.0), "has no tdpa"),
            (
                Some(vec!["wave"]),
                Some(-1.0),
                None,
                "must be finite and > 0",
            ),
            (None, Some(20.0), None, "parameters of --compare"),
        ] {
            let f = SweepFile {
                compare: list.map(|l| l.into_iter().map(String::from).collect()),
                wave_b,
                tdpa_alpha_max: alpha,
                ..SweepFile::default()
            };
            let e = format!("{:#}", expand(&f, &|_| Ok(1.0)).unwrap_err());
            assert!(e.contains(needle), "{needle}: {e}");
        }
        // The TDPA controller: taken by the tdpa runs, refused without them or unknown.
        let with = |list: Option<Vec<&str>>, c: &str| SweepFile {
            compare: list.map(|l| l.into_iter().map(String::from).collect()),
            tdpa_controller: Some(c.into()),
            ..SweepFile::default()
        };
        let s = schemes(&with(Some(vec!["raw", "tdpa"]), "instant")).unwrap();
        assert_eq!(
            s[1].tdpa_params().map(|p| p.1),
            Some(None),
            "instant: no step bound"
        );
        for (f, needle) in [
            (
                with(Some(vec!["raw", "tdpa"]), "fast"),
                "expected bounded or instant",
            ),
            (with(Some(vec!["raw", "wave"]), "instant"), "has no tdpa"),
            (with(None, "instant"), "parameters of --compare"),
        ] {
            let e = format!("{:#}", schemes(&f).unwrap_err());
            assert!(e.contains(needle), "{needle}: {e}");
        }
    }
}
