//! `report --table DIR...`: ad-hoc runs (hand-started or `run`s) gathered into one
//! table, one row per run directory, from its `manifest.json` and `check.json` (the
//! check is run when `check.json` is missing). A directory that is not a run is a
//! row saying why, not an abort, so one bad path does not hide the others.

use super::html::Page;
use anyhow::Result;
use std::path::{Path, PathBuf};

/// The columns of the table.
pub const HEAD: [&str; 14] = [
    "run",
    "mode",
    "T (s)",
    "k",
    "Ke",
    "be",
    "d",
    "predicted",
    "ρ",
    "observed",
    "status",
    "mean delay u1/u2 (ticks)",
    "deadline misses",
    "note",
];

fn row(dir: &Path) -> Result<Vec<String>> {
    let man: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("manifest.json"))
            .map_err(|e| anyhow::anyhow!("no manifest.json ({e})"))?,
    )?;
    let c: serde_json::Value = match std::fs::read_to_string(dir.join("check.json")) {
        Ok(t) => serde_json::from_str(&t)?,
        Err(_) => serde_json::to_value(crate::cli::check::check_dir(dir, 1e-12)?)?,
    };
    let cfg = &man["config"];
    let mean = |u: usize| -> String {
        let (mut s, mut n) = (0.0, 0.0);
        if let Some(m) = c["effective_delay"][u]["xj_age_ticks"].as_object() {
            for (k, v) in m {
                if let (Ok(a), Some(v)) = (k.parse::<f64>(), v.as_f64()) {
                    s += a * v;
                    n += v;
                }
            }
        }
        if n > 0.0 {
            format!("{:.2}", s / n)
        } else {
            "-".into()
        }
    };
    let misses = c["deadline_misses"]
        .as_array()
        .map(|m| {
            m.iter()
                .map(|u| format!("{:.2} %", 100.0 * u["rate"].as_f64().unwrap_or(0.0)))
                .collect::<Vec<_>>()
                .join(" / ")
        })
        .unwrap_or_else(|| "-".into());
    Ok(vec![
        dir.display().to_string(),
        man["mode"].as_str().unwrap_or("?").to_string(),
        cfg["period_s"].to_string(),
        cfg["ve"]["k"].to_string(),
        cfg["couplings"][0]["ke"].to_string(),
        cfg["couplings"][0]["be"].to_string(),
        cfg["delays"][0].to_string(),
        c["predicted"].as_str().unwrap_or("?").to_string(),
        c["max_root_modulus"]
            .as_f64()
            .map_or("?".into(), |r| format!("{r:.6}")),
        c["observed"]["observed"]
            .as_str()
            .unwrap_or("?")
            .to_string(),
        c["status"].as_str().unwrap_or("?").to_string(),
        format!("{} / {}", mean(0), mean(1)),
        misses,
        String::new(),
    ])
}

/// The table page over `dirs`.
pub fn page(dirs: &[PathBuf]) -> Result<String> {
    let mut page = Page::new(&format!("hapticnet runs: {} directories", dirs.len()));
    page.section("Runs");
    let mut rows = Vec::new();
    let mut links = Vec::new();
    for d in dirs {
        rows.push(row(d).unwrap_or_else(|e| {
            let mut r = vec![String::new(); HEAD.len()];
            r[0] = d.display().to_string();
            r[HEAD.len() - 1] = format!("not a run directory: {e:#}");
            r
        }));
        // Absolute, so the link holds wherever --out puts the page.
        links.push(
            std::fs::canonicalize(d.join("check.json"))
                .ok()
                .map(|p| p.display().to_string()),
        );
    }
    page.table_linked(&HEAD, &rows, &links);
    Ok(page.finish())
}
