//! The loop's parameters: ONE definition and one set of defaults for every command
//! that builds the two-user loop (`run`, `server`, `simulate`, `predict`, `margin`,
//! `design`; `sweep` passes its points to `run`). A client takes its loop from the
//! server's Welcome and has none of these flags.
//!
//! Defaults: the real-time product's loop (T = 1 ms, k = 10 N/m, d = 1 tick, the
//! thesis's x-axis plant) with the coupling that `run` designs for it. `--preset
//! thesis` is the thesis's analysis loop instead (T = 0.01 s, Ke = 1 N/m, be = 17
//! N·s/m); a flag given beside a preset overrides the preset's value.

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use sim::netloop::LoopConfig;

pub use super::jitter_args::JitterArgs;
pub use super::profile_args::parse_profile;

/// The defaults every command shares.
pub mod defaults {
    /// VE spring k, N/m.
    pub const K_N_PER_M: f64 = 10.0;
    /// VE damper b, N·s/m.
    pub const B_NS_PER_M: f64 = 0.0;
    /// Cross-path delay d, ticks.
    pub const DELAY_TICKS: usize = 1;
    /// Plant input gain Ks.
    pub const KS: f64 = 1.0;
    /// Sample period T, s (1 kHz, the haptic loop's rate).
    pub const PERIOD_S: f64 = 0.001;
    /// Plant.
    pub const PLANT: &str = "thesis-x";
    /// Active axes.
    pub const AXES: &str = "x";
    /// Thesis preset: sample period T, s (the thesis's analysis, ch. 4).
    pub const THESIS_PERIOD_S: f64 = 0.01;
    /// Thesis preset: coupling spring Ke, N/m.
    pub const THESIS_KE_N_PER_M: f64 = 1.0;
    /// Thesis preset: coupling damper be, N·s/m.
    pub const THESIS_BE_NS_PER_M: f64 = 17.0;
}

/// A named set of defaults.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// The thesis's loop: T = 0.01 s, k = 10 N/m, Ke = 1 N/m, be = 17 N·s/m, d = 1
    /// (sessions: lockstep, 30 s).
    Thesis,
}

/// The loop without its coupling: what `design` designs a coupling for.
#[derive(Debug, Clone, Default, Args)]
pub struct PlantLoopArgs {
    /// Preset defaults (`thesis`: T = 0.01 s, Ke = 1 N/m, be = 17 N·s/m; sessions
    /// lockstep, 30 s). Flags given beside it override it.
    #[arg(long, value_enum)]
    pub preset: Option<Preset>,
    /// VE spring k, N/m [default: 10].
    #[arg(long, allow_negative_numbers = true)]
    pub k: Option<f64>,
    /// VE damper b, N·s/m [default: 0, a spring only].
    #[arg(long, allow_negative_numbers = true)]
    pub b: Option<f64>,
    /// Cross-path delay d, ticks [default: 1].
    #[arg(long)]
    pub delay: Option<usize>,
    /// Delay seen by user 2 (d12), ticks, if different from --delay (offline
    /// commands only: the networked loop has one cross delay).
    #[arg(long)]
    pub delay2: Option<usize>,
    /// Plant input gain Ks [default: 1].
    #[arg(long, allow_negative_numbers = true)]
    pub ks: Option<f64>,
    /// Sample period T, s [default: 0.001; thesis preset: 0.01].
    #[arg(long, allow_negative_numbers = true)]
    pub period: Option<f64>,
    /// Plant: thesis-x|y|z, derived-x|y|z, first-order[:K,m,b], tf:NUM/DEN, nonlinear
    /// [default: thesis-x].
    #[arg(long)]
    pub plant: Option<String>,
    /// Active axes: x or xyz [default: x].
    #[arg(long)]
    pub axes: Option<String>,
}

/// The coupling (Ke, be): given, from a preset, or designed.
#[derive(Debug, Clone, Default, Args)]
pub struct CouplingArgs {
    /// Coupling spring Ke, N/m [default: designed for this loop, as `run` designs
    /// it; thesis preset: 1].
    #[arg(long, allow_negative_numbers = true)]
    pub ke: Option<f64>,
    /// Coupling damper be, N·s/m [default: designed; thesis preset: 17].
    #[arg(long, allow_negative_numbers = true)]
    pub be: Option<f64>,
}

/// The two-user loop's parameters (flags).
#[derive(Debug, Clone, Default, Args)]
pub struct LoopArgs {
    /// Everything but the coupling.
    #[command(flatten)]
    pub plant_loop: PlantLoopArgs,
    /// The coupling.
    #[command(flatten)]
    pub coupling: CouplingArgs,
    /// The cross-path scheme.
    #[command(flatten)]
    pub scheme: super::scheme_args::SchemeArgs,
}

/// Where the coupling (Ke, be) came from.
#[derive(Debug, Clone, PartialEq)]
pub enum CouplingSource {
    /// Both values given on the command line.
    Given,
    /// The preset's values.
    Preset,
    /// Designed for this loop (`sim::design::recommend_widening` on the main-job
    /// grid with a one-tick delay margin), the design's one-line description.
    Designed(String),
}

/// The loop's parameters with every default applied.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopParams {
    /// VE spring k, N/m.
    pub k: f64,
    /// VE damper b, N·s/m.
    pub b: f64,
    /// Coupling spring Ke, N/m.
    pub ke: f64,
    /// Coupling damper be, N·s/m.
    pub be: f64,
    /// Cross-path delay d, ticks.
    pub delay: usize,
    /// User 2's cross-path delay, ticks, if different.
    pub delay2: Option<usize>,
    /// Plant input gain Ks.
    pub ks: f64,
    /// Sample period T, s.
    pub period: f64,
    /// Plant name.
    pub plant: String,
    /// Active axes (`x` or `xyz`).
    pub axes: String,
    /// Where (Ke, be) came from.
    pub coupling_source: CouplingSource,
    /// The cross-path scheme (the design is the raw loop's).
    pub scheme: sim::netloop::scheme::Scheme,
}

impl PlantLoopArgs {
    /// The flags given on the command line (for refusing them where they would be
    /// ignored).
    pub fn given(&self) -> Vec<&'static str> {
        [
            ("--preset", self.preset.is_some()),
            ("--k", self.k.is_some()),
            ("--b", self.b.is_some()),
            ("--delay", self.delay.is_some()),
            ("--delay2", self.delay2.is_some()),
            ("--ks", self.ks.is_some()),
            ("--period", self.period.is_some()),
            ("--plant", self.plant.is_some()),
            ("--axes", self.axes.is_some()),
        ]
        .into_iter()
        .filter_map(|(f, on)| on.then_some(f))
        .collect()
    }

    /// These parameters with the defaults applied and a placeholder coupling
    /// (Ke = be = 0, [`CouplingSource::Given`]): the template `design` works on.
    pub fn resolve_without_coupling(&self) -> LoopParams {
        let thesis = self.preset == Some(Preset::Thesis);
        LoopParams {
            k: self.k.unwrap_or(defaults::K_N_PER_M),
            b: self.b.unwrap_or(defaults::B_NS_PER_M),
            ke: 0.0,
            be: 0.0,
            delay: self.delay.unwrap_or(defaults::DELAY_TICKS),
            delay2: self.delay2,
            ks: self.ks.unwrap_or(defaults::KS),
            period: self.period.unwrap_or(if thesis {
                defaults::THESIS_PERIOD_S
            } else {
                defaults::PERIOD_S
            }),
            plant: self
                .plant
                .clone()
                .unwrap_or_else(|| defaults::PLANT.to_string()),
            axes: self
                .axes
                .clone()
                .unwrap_or_else(|| defaults::AXES.to_string()),
            coupling_source: CouplingSource::Given,
            scheme: sim::netloop::scheme::Scheme::Raw,
        }
    }
}

impl LoopArgs {
    /// The flags given on the command line.
    pub fn given(&self) -> Vec<&'static str> {
        let mut g = self.plant_loop.given();
        if self.coupling.ke.is_some() {
            g.push("--ke");
        }
        if self.coupling.be.is_some() {
            g.push("--be");
        }
        g.extend(self.scheme.given());
        g
    }

    /// The parameters with every default applied. Without `--ke`/`--be` (and no
    /// preset) the coupling is designed for this loop, as `run` designs it; a value
    /// given for one of them overrides the design's.
    pub fn resolve(&self) -> Result<LoopParams> {
        let mut p = self.plant_loop.resolve_without_coupling();
        let c = &self.coupling;
        if self.plant_loop.preset == Some(Preset::Thesis) {
            p.ke = defaults::THESIS_KE_N_PER_M;
            p.be = defaults::THESIS_BE_NS_PER_M;
            p.coupling_source = CouplingSource::Preset;
        } else if c.ke.is_none() || c.be.is_none() {
            let (ke, be, note) = design_coupling(&p)?;
            p.ke = ke;
            p.be = be;
            p.coupling_source = CouplingSource::Designed(note);
        }
        if let Some(v) = c.ke {
            p.ke = v;
        }
        if let Some(v) = c.be {
            p.be = v;
        }
        if c.ke.is_some() && c.be.is_some() {
            p.coupling_source = CouplingSource::Given;
        }
        p.scheme = self.scheme.resolve(p.be)?;
        Ok(p)
    }
}

/// The coupling `run` designs for the loop `p` (its Ke and be are ignored): the
/// main-job grid, widened until the optimum is inside, with a one-tick delay
/// margin. Returns (Ke N/m, be N·s/m, a one-line description with the margin).
pub fn design_coupling(p: &LoopParams) -> Result<(f64, f64, String)> {
    let template = p.to_config_unchecked_coupling()?;
    let (ke, be) = sim::design::main_job_grid();
    let w = sim::design::recommend_widening(&template, &ke, &be, 3)
        .context("no (Ke, be) on the design grid is stable with a one-tick margin")?;
    let r = &w.pick;
    let note = format!(
        "design: Ke = {} N/m, be = {} N·s/m (rho = {:.4} at d = {}, {:.4} at d + 1){}",
        r.ke,
        r.be,
        r.rho_d,
        p.delay,
        r.rho_d_plus_1,
        super::margin::design_note(&template, &w)
    );
    Ok((r.ke, r.be, note))
}

impl LoopParams {
    /// The loop config (thesis steps R₁ = +1 N, R₂ = −1 N at tick 0), validated.
    pub fn to_config(&self) -> Result<LoopConfig> {
        let mut cfg = self.to_config_unchecked_coupling()?;
        cfg.scheme = self.scheme;
        cfg.validate().context("invalid loop parameters")?;
        Ok(cfg)
    }

    /// The loop config, validated except for the coupling (a design template).
    fn to_config_unchecked_coupling(&self) -> Result<LoopConfig> {
        let plant = super::replay_plant::plant_spec(&self.plant)?;
        let mut cfg = LoopConfig::symmetric(
            plant,
            self.period,
            self.delay,
            self.ke,
            self.be,
            self.k,
            self.b,
            self.ks,
        );
        if let Some(d2) = self.delay2 {
            cfg.delays[1] = d2;
        }
        cfg.axes = parse_axes(&self.axes)?;
        if self.coupling_source == CouplingSource::Given && self.ke == 0.0 && self.be == 0.0 {
            // A design template: validate everything else with a harmless coupling.
            let mut probe = cfg.clone();
            probe.couplings = [sim::netloop::Coupling { ke: 1.0, be: 1.0 }; 2];
            probe.validate().context("invalid loop parameters")?;
        }
        Ok(cfg)
    }

    /// These parameters as command-line flags (for spawning a server with them).
    pub fn to_flags(&self) -> Vec<String> {
        let mut f: Vec<String> = [
            ("--k", self.k.to_string()),
            ("--b", self.b.to_string()),
            ("--ke", self.ke.to_string()),
            ("--be", self.be.to_string()),
            ("--delay", self.delay.to_string()),
            ("--ks", self.ks.to_string()),
            ("--period", self.period.to_string()),
            ("--plant", self.plant.clone()),
            ("--axes", self.axes.clone()),
        ]
        .into_iter()
        // `--flag=value` so that values starting with '-' are not taken as flags.
        .map(|(name, v)| format!("{name}={v}"))
        .collect();
        if let Some(d2) = self.delay2 {
            f.push(format!("--delay2={d2}"));
        }
        f.extend(super::scheme_args::scheme_flags(&self.scheme));
        f
    }

    /// One line naming the loop: `T = .. s, k = .., b = .., Ke = .., be = .., d = ..`
    /// and where the coupling came from.
    pub fn describe(&self) -> String {
        let src = match &self.coupling_source {
            CouplingSource::Given => "given",
            CouplingSource::Preset => "thesis preset",
            CouplingSource::Designed(_) => "designed",
        };
        format!(
            "T = {} s, k = {} N/m, b = {} N·s/m, Ke = {} N/m, be = {} N·s/m ({src}), d = {}{} ticks, plant {}, axes {}{}",
            self.period,
            self.k,
            self.b,
            self.ke,
            self.be,
            self.delay,
            self.delay2.map(|d| format!("/{d}")).unwrap_or_default(),
            self.plant,
            self.axes,
            match self.scheme {
                sim::netloop::scheme::Scheme::Raw => String::new(),
                s => format!(", scheme {}", s.describe()),
            }
        )
    }
}

/// Parses `--axes`.
pub fn parse_axes(s: &str) -> Result<[bool; 3]> {
    Ok(match s {
        "x" => [true, false, false],
        "xyz" => [true, true, true],
        o => anyhow::bail!("--axes: expected x or xyz, got '{o}'"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        l: LoopArgs,
    }

    fn parse(args: &[&str]) -> LoopArgs {
        Cli::try_parse_from(std::iter::once("x").chain(args.iter().copied()))
            .unwrap()
            .l
    }

    #[test]
    fn defaults_are_1khz_with_the_designed_coupling() {
        let p = parse(&[]).resolve().unwrap();
        assert_eq!(p.period, 0.001);
        assert_eq!(p.k, 10.0);
        assert!(matches!(p.coupling_source, CouplingSource::Designed(_)));
        // The design is the one `run` uses: a stable loop with a one-tick margin.
        let cfg = p.to_config().unwrap();
        let pr = sim::predict::predict(&cfg, sim::plant::Axis::X).unwrap();
        assert_eq!(pr.verdict, sim::stability::Verdict::Stable);
        assert!(p.ke > 1.0 && p.be > 0.0, "{p:?}");
    }

    #[test]
    fn the_thesis_preset_and_overrides() {
        let p = parse(&["--preset", "thesis"]).resolve().unwrap();
        assert_eq!((p.period, p.ke, p.be), (0.01, 1.0, 17.0));
        assert_eq!(p.coupling_source, CouplingSource::Preset);
        let p = parse(&["--preset", "thesis", "--be", "14.8", "--k", "30"])
            .resolve()
            .unwrap();
        assert_eq!((p.period, p.k, p.ke, p.be), (0.01, 30.0, 1.0, 14.8));
        let p = parse(&["--ke", "5", "--be", "2"]).resolve().unwrap();
        assert_eq!(p.coupling_source, CouplingSource::Given);
        assert_eq!(p.period, 0.001);
    }

    #[test]
    fn given_flags_are_named_and_bad_values_refused() {
        assert!(parse(&[]).given().is_empty());
        assert_eq!(parse(&["--k", "3", "--be", "1"]).given(), ["--k", "--be"]);
        let cfg = |a: &[&str]| parse(a).resolve().and_then(|p| p.to_config());
        assert!(cfg(&["--ke", "1", "--be", "1"]).is_ok());
        assert!(cfg(&["--ke", "1", "--be", "1", "--axes", "xy"]).is_err());
        assert!(cfg(&["--ke", "1", "--be", "1", "--period", "-1"]).is_err());
    }

    #[test]
    fn flags_round_trip() {
        let p = parse(&["--k", "30", "--ke", "-2", "--be", "14.8", "--delay2", "3"])
            .resolve()
            .unwrap();
        let flags = p.to_flags();
        let args: Vec<&str> = flags.iter().map(String::as_str).collect();
        let q = parse(&args).resolve().unwrap();
        assert_eq!(p, q);
    }

    #[test]
    fn the_scheme_flags() {
        use sim::netloop::scheme::Scheme;
        let p = parse(&["--ke", "1300", "--be", "33"]).resolve().unwrap();
        assert_eq!(p.scheme, Scheme::Raw);
        assert!(p.to_flags().iter().all(|f| !f.starts_with("--scheme")));
        let p = parse(&[
            "--ke", "1300", "--be", "33", "--scheme", "wave", "--wave-b", "20",
        ])
        .resolve()
        .unwrap();
        assert_eq!(p.scheme, Scheme::Wave { b_ns_per_m: 20.0 });
        assert_eq!(p.to_config().unwrap().scheme, p.scheme);
        let flags = p.to_flags();
        let args: Vec<&str> = flags.iter().map(String::as_str).collect();
        assert_eq!(parse(&args).resolve().unwrap(), p);
        let p = parse(&["--ke", "1", "--be", "1", "--scheme", "tdpa"])
            .resolve()
            .unwrap();
        assert!(matches!(p.scheme, Scheme::Tdpa { .. }));
        // Refused: an unknown scheme, a parameter of another scheme, a bad value.
        let err = |a: &[&str]| parse(a).resolve().and_then(|p| p.to_config()).is_err();
        assert!(err(&["--ke", "1", "--be", "1", "--scheme", "waves"]));
        assert!(err(&["--ke", "1", "--be", "1", "--wave-b", "20"]));
        assert!(err(&[
            "--ke",
            "1",
            "--be",
            "1",
            "--scheme",
            "wave",
            "--tdpa-alpha-max",
            "5"
        ]));
        assert!(err(&[
            "--ke", "1", "--be", "1", "--scheme", "wave", "--wave-b", "-1"
        ]));
        assert!(err(&[
            "--ke",
            "1",
            "--be",
            "1",
            "--scheme",
            "tdpa",
            "--tdpa-alpha-max",
            "0"
        ]));
    }
}
