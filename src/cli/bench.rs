//! `hapticnet bench`: every performance figure of issue #7 beside a baseline
//! measured in the same run, with the ratio `value / baseline`.
//!
//! Absolute numbers drift on a shared machine; the ratio against a baseline taken
//! seconds apart on the same machine is what the figures are judged by. Each group
//! lives in its own submodule: [`jury`] (Jury map vs numpy), [`sim_loop`] (offline
//! ticks/s vs a hand-inlined loop), [`codec`] (encode/decode vs memcpy), [`net`]
//! (lockstep RTT vs plain UDP ping-pong), [`rt`] (pacer lateness vs busy spin) and
//! [`live`] (the clients' lateness with and without `run --live`).

mod codec;
mod jury;
mod jury_delay;
mod live;
mod net;
pub(crate) use net::pct;
mod rt;
mod sim_loop;

use anyhow::{bail, Result};
use clap::Args;
use std::io::Write;

/// Arguments of `bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Short runs (fewer repeats, 3 s real-time loops instead of 30 s).
    #[arg(long)]
    pub quick: bool,
    /// Print one JSON object keyed by figure name instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Comma-separated groups to run (jury, sim, codec, net, rt, live); default all.
    #[arg(long)]
    pub only: Option<String>,
    /// Python interpreter for the numpy baselines.
    #[arg(long, default_value = "python3")]
    pub python: String,
}

/// Which way a figure is better.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Better {
    /// Smaller values are better (times, latencies).
    Lower,
    /// Larger values are better (rates).
    Higher,
}

/// One measured figure beside its baseline.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Key in the JSON object.
    pub name: String,
    /// The measured value.
    pub value: f64,
    /// The baseline measured in the same run, or None when unavailable.
    pub baseline: Option<f64>,
    /// Unit of both value and baseline.
    pub unit: &'static str,
    /// Which way is better.
    pub better: Better,
    /// What the baseline is.
    pub baseline_what: String,
    /// The target in words, if the issue sets one.
    pub target: Option<String>,
    /// Whether the target is met.
    pub met: Option<bool>,
    /// Anything else worth printing (agreement checks, settings applied).
    pub note: Option<String>,
}

impl Figure {
    /// A figure without target or note.
    pub fn new(
        name: &str,
        value: f64,
        baseline: Option<f64>,
        unit: &'static str,
        better: Better,
        baseline_what: &str,
    ) -> Figure {
        Figure {
            name: name.to_string(),
            value,
            baseline,
            unit,
            better,
            baseline_what: baseline_what.to_string(),
            target: None,
            met: None,
            note: None,
        }
    }

    /// `value / baseline`, if there is a usable baseline.
    pub fn ratio(&self) -> Option<f64> {
        self.baseline
            .filter(|b| *b != 0.0 && b.is_finite())
            .map(|b| self.value / b)
    }

    /// Sets the target text and whether it is met.
    pub fn target(mut self, text: &str, met: Option<bool>) -> Figure {
        self.target = Some(text.to_string());
        self.met = met;
        self
    }

    /// Adds a note.
    pub fn note(mut self, text: impl Into<String>) -> Figure {
        self.note = Some(text.into());
        self
    }

    fn json(&self) -> serde_json::Value {
        let num = |v: f64| {
            if v.is_finite() {
                serde_json::json!(v)
            } else {
                serde_json::Value::Null
            }
        };
        serde_json::json!({
            "value": num(self.value),
            "baseline": self.baseline.map_or(serde_json::Value::Null, num),
            "ratio": self.ratio().map_or(serde_json::Value::Null, num),
            "unit": self.unit,
            "better": match self.better { Better::Lower => "lower", Better::Higher => "higher" },
            "baseline_is": self.baseline_what,
            "target": self.target,
            "met": self.met,
            "note": self.note,
        })
    }
}

/// Settings shared by every group.
#[derive(Debug, Clone)]
pub struct Ctx {
    /// `--quick`.
    pub quick: bool,
    /// Python interpreter.
    pub python: String,
}

fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() {
        format!("{v}")
    } else if a >= 1e6 {
        format!("{v:.3e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.4}")
    }
}

fn print_table(figs: &[Figure]) {
    println!(
        "{:<34} {:>12} {:>12} {:>9} {:<8} {:<5} target / baseline",
        "figure", "value", "baseline", "ratio", "unit", "met"
    );
    for f in figs {
        let base = f.baseline.map_or("n/a".to_string(), fmt_num);
        let ratio = f.ratio().map_or("n/a".to_string(), |r| format!("{r:.3}"));
        let met = match f.met {
            Some(true) => "yes",
            Some(false) => "NO",
            None => "-",
        };
        println!(
            "{:<34} {:>12} {:>12} {:>9} {:<8} {:<5} {}{}",
            f.name,
            fmt_num(f.value),
            base,
            ratio,
            f.unit,
            met,
            f.target
                .as_deref()
                .map_or(String::new(), |t| format!("[{t}] ")),
            f.baseline_what
        );
        if let Some(n) = &f.note {
            println!("{:<34} note: {n}", "");
        }
    }
}

const GROUPS: [&str; 6] = ["jury", "sim", "codec", "net", "rt", "live"];

/// Runs `bench`.
pub fn run(a: &BenchArgs) -> Result<std::process::ExitCode> {
    let groups: Vec<String> = match &a.only {
        None => GROUPS.iter().map(|s| s.to_string()).collect(),
        Some(s) => s.split(',').map(|g| g.trim().to_string()).collect(),
    };
    for g in &groups {
        if !GROUPS.contains(&g.as_str()) {
            bail!("--only: unknown group '{g}' (known: {})", GROUPS.join(", "));
        }
    }
    let ctx = Ctx {
        quick: a.quick,
        python: a.python.clone(),
    };
    let mut figs = Vec::new();
    for g in &groups {
        if !a.json {
            eprintln!("bench: {g} ...");
        }
        let got = match g.as_str() {
            "jury" => jury::run(&ctx)?,
            "sim" => sim_loop::run(&ctx)?,
            "codec" => codec::run(&ctx)?,
            "net" => net::run(&ctx)?,
            "rt" => rt::run(&ctx)?,
            "live" => live::run(&ctx)?,
            o => bail!("unknown group {o}"),
        };
        if !a.json {
            print_table(&got);
            std::io::stdout().flush()?;
        }
        figs.extend(got);
    }
    if a.json {
        let mut m = serde_json::Map::new();
        for f in &figs {
            m.insert(f.name.clone(), f.json());
        }
        println!("{}", serde_json::Value::Object(m));
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// Best (smallest) wall time of `repeats` calls of `f`, in seconds, and the last result.
pub fn best_of<T>(repeats: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t0 = std::time::Instant::now();
        let r = std::hint::black_box(f());
        best = best.min(t0.elapsed().as_secs_f64());
        last = Some(r);
    }
    (best, last.expect("at least one repeat"))
}

/// Runs a compiled-in Python baseline script (`name`, source `script`) with `ctx`'s
/// interpreter, the JSON `request` on stdin, and returns its JSON answer (an
/// `error` key in it is an error).
pub fn run_python(
    ctx: &Ctx,
    name: &str,
    script: &str,
    request: &serde_json::Value,
) -> Result<serde_json::Value> {
    use anyhow::Context;
    use std::process::{Command, Stdio};
    let dir = std::env::temp_dir().join(format!("hapticnet-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let path = dir.join(name);
    std::fs::write(&path, script)?;
    let run = || -> Result<serde_json::Value> {
        let mut child = Command::new(&ctx.python)
            .arg(&path)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot start {}", ctx.python))?;
        child
            .stdin
            .take()
            .context("python stdin")?
            .write_all(request.to_string().as_bytes())?;
        let out = child.wait_with_output()?;
        anyhow::ensure!(
            out.status.success(),
            "python baseline {name} failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
        let v: serde_json::Value =
            serde_json::from_slice(&out.stdout).context("python baseline output")?;
        if let Some(e) = v.get("error") {
            bail!("python baseline {name}: {e}");
        }
        Ok(v)
    };
    let r = run();
    let _ = std::fs::remove_dir_all(&dir);
    r
}
