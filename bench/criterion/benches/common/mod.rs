//! Shared by the criterion benches: each bench, after criterion has measured it, reads
//! criterion's own mean back and runs the Python baseline of the same algorithm in the
//! same session (`bench/python/*.py`, the scripts `hapticnet bench` also runs), so the
//! ratio is printed next to criterion's numbers.
//!
//! Python is optional: without `python3` (or `$PYTHON`) and numpy the bench says so and
//! prints criterion's numbers alone.

use criterion::Criterion;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// Where criterion writes its estimates (`$CARGO_TARGET_DIR/criterion`, else the
/// workspace's `target/criterion`), set explicitly so that it can be read back.
pub fn out_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/target")));
    target.join("criterion")
}

/// When this bench process configured criterion: estimates older than this were left
/// by an earlier run and are not this run's.
static STARTED: std::sync::OnceLock<std::time::SystemTime> = std::sync::OnceLock::new();

/// A criterion configured from the command line, writing to [`out_dir`].
pub fn criterion() -> Criterion {
    STARTED.get_or_init(std::time::SystemTime::now);
    Criterion::default()
        .output_directory(&out_dir())
        .configure_from_args()
}

/// Criterion's mean time per iteration, in seconds, of `group/id` in this session
/// (`None` when it was not measured, e.g. filtered out or `--test`: a
/// `new/estimates.json` written before this process configured criterion is an
/// earlier run's and is not read).
pub fn mean_s(group: &str, id: &str) -> Option<f64> {
    let p = out_dir().join(group).join(id).join("new/estimates.json");
    let written = std::fs::metadata(&p).ok()?.modified().ok()?;
    if written < *STARTED.get()? {
        eprintln!(
            "{}: left by an earlier run (this run did not measure {group}/{id}); not used",
            p.display()
        );
        return None;
    }
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(p).ok()?).ok()?;
    v["mean"]["point_estimate"].as_f64().map(|ns| ns * 1e-9)
}

/// Runs `bench/python/<script>` with `request` as JSON on stdin; its JSON answer.
pub fn python(script: &str, request: &serde_json::Value) -> Result<serde_json::Value, String> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../python/").to_string() + script;
    let exe = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let mut child = Command::new(&exe)
        .arg(&path)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {exe}: {e}"))?;
    child
        .stdin
        .take()
        .ok_or("no stdin")?
        .write_all(request.to_string().as_bytes())
        .map_err(|e| e.to_string())?;
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).trim().to_string());
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| e.to_string())?;
    match v.get("error") {
        Some(e) => Err(e.to_string()),
        None => Ok(v),
    }
}

/// Prints one ratio line: ours and the baseline in seconds per `unit`.
pub fn print_ratio(what: &str, ours_s: f64, baseline_s: f64, unit: &str, baseline: &str) {
    println!(
        "ratio  {what}: ours {:.4e} s/{unit}, {baseline} {:.4e} s/{unit} -> {:.1}x faster",
        ours_s,
        baseline_s,
        baseline_s / ours_s
    );
}
