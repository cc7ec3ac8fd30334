//! Sweep outputs: `sweep.csv`, the confusion matrix, the boundary comparison and
//! the maps with the predicted boundary drawn on top.

use super::RunResult;
use anyhow::Result;
use plot::{Category, Marker, Overlay, RegionMap};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

const OBSERVED: [&str; 4] = ["converging", "diverging", "undecided", "failed"];
const PREDICTED: [&str; 3] = ["stable", "unstable", "marginal"];

fn csv(out: &Path, rs: &[RunResult]) -> Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(out.join("sweep.csv"))?);
    writeln!(
        w,
        "index,mode,period_s,k,b,ke,be,delay,tick_jitter,playout,netem_up,netem_down,duration_s,predicted,rho,observed,agree,replay_holds,dir,error,complete,status"
    )?;
    for r in rs {
        let s = &r.spec;
        let q =
            |o: &Option<String>| format!("\"{}\"", o.clone().unwrap_or_default().replace('"', "'"));
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            s.index,
            s.mode,
            s.period,
            s.k,
            s.b,
            s.ke,
            s.be,
            s.delay,
            q(&s.tick_jitter),
            s.playout.map_or(String::new(), |p| p.to_string()),
            q(&s.netem_up),
            q(&s.netem_down),
            s.duration,
            r.predicted,
            r.rho,
            r.observed,
            r.agree.map_or("undecided".into(), |a| a.to_string()),
            r.replay_holds,
            r.dir,
            q(&r.error),
            r.complete.map_or("unknown".into(), |c| c.to_string()),
            r.status
        )?;
    }
    w.flush()?;
    Ok(())
}

fn confusion(rs: &[RunResult]) -> (BTreeMap<(String, String), usize>, Vec<String>) {
    let mut m = BTreeMap::new();
    for r in rs {
        *m.entry((r.predicted.clone(), r.observed.clone()))
            .or_insert(0) += 1;
    }
    let mut lines = vec![format!(
        "{:>12} | {}",
        "predicted \\ observed",
        OBSERVED.map(|o| format!("{o:>10}")).join(" ")
    )];
    for p in PREDICTED {
        let row: Vec<String> = OBSERVED
            .iter()
            .map(|o| {
                format!(
                    "{:>10}",
                    m.get(&(p.to_string(), o.to_string())).unwrap_or(&0)
                )
            })
            .collect();
        lines.push(format!("{p:>20} | {}", row.join(" ")));
    }
    (m, lines)
}

/// Predicted boundary crossings in be for one configuration, scanning `lo..hi`
/// finely with the Jury test; each crossing is refined by bisection to 1e-6.
fn be_crossings(template: &RunResult, lo: f64, hi: f64) -> Vec<f64> {
    let verdict = |be: f64| -> Option<bool> {
        let mut s = template.spec.clone();
        s.be = be;
        let c = s.loop_config().ok()?;
        let p = sim::predict::predict(&c, sim::plant::Axis::X).ok()?;
        Some(p.verdict == sim::stability::Verdict::Stable)
    };
    let n = 400;
    let mut out = Vec::new();
    let mut prev = verdict(lo);
    for i in 1..=n {
        let be = lo + (hi - lo) * i as f64 / n as f64;
        let v = verdict(be);
        if let (Some(a), Some(b)) = (prev, v) {
            if a != b {
                let (mut l, mut h) = (be - (hi - lo) / n as f64, be);
                while h - l > 1e-6 {
                    let m = 0.5 * (l + h);
                    if verdict(m) == Some(a) {
                        l = m;
                    } else {
                        h = m;
                    }
                }
                out.push(0.5 * (l + h));
            }
        }
        prev = v;
    }
    out
}

fn distinct(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut d: Vec<f64> = v.collect();
    d.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    d.dedup();
    d
}

fn categories() -> Vec<Category> {
    let c = [
        (80, 170, 90),
        (220, 90, 90),
        (250, 215, 140),
        (170, 170, 170),
    ];
    OBSERVED
        .iter()
        .zip(c)
        .map(|(n, rgb)| Category {
            name: format!("observed {n}"),
            rgb,
        })
        .collect()
}

fn class(o: &str) -> u8 {
    OBSERVED.iter().position(|x| *x == o).unwrap_or(3) as u8
}

/// Map over (be, d) with the predicted boundary per d; returns report lines.
fn be_d_map(out: &Path, rs: &[RunResult]) -> Result<Vec<String>> {
    let bes = distinct(rs.iter().map(|r| r.spec.be));
    let ds = distinct(rs.iter().map(|r| r.spec.delay as f64));
    let mut cells = vec![3u8; bes.len() * ds.len()];
    for r in rs {
        let i = bes.iter().position(|b| *b == r.spec.be).unwrap_or(0);
        let j = ds
            .iter()
            .position(|d| *d == r.spec.delay as f64)
            .unwrap_or(0);
        cells[j * bes.len() + i] = class(&r.observed);
    }
    let step = if bes.len() > 1 { bes[1] - bes[0] } else { 1.0 };
    let (lo, hi) = (bes[0] - step / 2.0, bes[bes.len() - 1] + step / 2.0);
    let mut overlays = Vec::new();
    let mut lines = Vec::new();
    for (j, &d) in ds.iter().enumerate() {
        let Some(t) = rs.iter().find(|r| r.spec.delay as f64 == d) else {
            continue;
        };
        let xs = be_crossings(t, lo, hi);
        for (n, x) in xs.iter().enumerate() {
            overlays.push(Overlay {
                name: if overlays.is_empty() && n == 0 {
                    "predicted boundary (Jury)".into()
                } else {
                    String::new()
                },
                points: vec![(*x, d - 0.5), (*x, d + 0.5)],
                rgb: (0, 0, 0),
            });
        }
        // Observed boundary: between the last converging and the first diverging be.
        let row: Vec<(f64, &str)> = bes
            .iter()
            .enumerate()
            .map(|(i, b)| (*b, OBSERVED[cells[j * bes.len() + i] as usize]))
            .collect();
        let last_conv = row
            .iter()
            .filter(|(_, o)| *o == "converging")
            .map(|(b, _)| *b)
            .fold(f64::NAN, f64::max);
        let first_div = row
            .iter()
            .filter(|(_, o)| *o == "diverging")
            .map(|(b, _)| *b)
            .fold(f64::NAN, f64::min);
        let brackets = xs.len() == 1 && last_conv < xs[0] && first_div > xs[0];
        lines.push(format!(
            "d = {d}: predicted boundary at be = {}; observed: converging up to be = {}, diverging from be = {}{}",
            if xs.is_empty() {
                "none in range".into()
            } else {
                xs.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", ")
            },
            if last_conv.is_nan() { "-".into() } else { format!("{last_conv}") },
            if first_div.is_nan() { "-".into() } else { format!("{first_div}") },
            if brackets {
                " — the observed boundary brackets the predicted one"
            } else {
                " — the observed boundary does not bracket the predicted one (see the runs)"
            },
        ));
    }
    let t = &rs[0].spec;
    let mut markers = Vec::new();
    if let Some((ke, be)) = sim::design::thesis_pick(t.k, t.b) {
        if rs.iter().all(|r| r.spec.ke == ke) && be >= lo && be <= hi {
            for (j, &d) in ds.iter().enumerate() {
                markers.push(Marker {
                    label: if j == 0 {
                        format!("thesis pick (Ke, be) = ({ke}, {be})")
                    } else {
                        String::new()
                    },
                    at: (be, d),
                    rgb: (20, 40, 200),
                });
            }
        }
    }
    let map = RegionMap {
        title: format!(
            "Observed over (be, d): k = {} N/m, Ke = {} N/m, T = {} s, {}",
            t.k, t.ke, t.period, t.mode
        ),
        x_label: "be (N·s/m)".into(),
        y_label: "delay d (ticks)".into(),
        xs: bes,
        ys: ds,
        cells,
        categories: categories(),
        overlays,
        markers,
    };
    for f in ["map.png", "map.svg"] {
        map.write(&out.join(f))?;
    }
    Ok(lines)
}

/// Map over (Ke, be) with the predicted boundary (one d, k, b).
fn ke_be_map(out: &Path, rs: &[RunResult]) -> Result<()> {
    let kes = distinct(rs.iter().map(|r| r.spec.ke));
    let bes = distinct(rs.iter().map(|r| r.spec.be));
    let mut cells = vec![3u8; kes.len() * bes.len()];
    for r in rs {
        let i = kes.iter().position(|k| *k == r.spec.ke).unwrap_or(0);
        let j = bes.iter().position(|b| *b == r.spec.be).unwrap_or(0);
        cells[j * kes.len() + i] = class(&r.observed);
    }
    let t = rs[0].spec.loop_config()?;
    let fine = sim::region::Grid::uniform(
        kes[kes.len() - 1],
        (kes[kes.len() - 1] / 400.0).max(1e-6),
        bes[bes.len() - 1],
        (bes[bes.len() - 1] / 400.0).max(1e-6),
    );
    let m = sim::region::jury_map(&t, sim::plant::Axis::X, &fine, 1.0, &|| {})?;
    let bounds = m.be_bounds();
    let upper: Vec<(f64, f64)> = bounds
        .iter()
        .filter_map(|(k, b)| b.map(|b| (*k, b.1)))
        .collect();
    let lower: Vec<(f64, f64)> = bounds
        .iter()
        .filter_map(|(k, b)| b.map(|b| (*k, b.0)))
        .collect();
    let s = &rs[0].spec;
    let map = RegionMap {
        title: format!(
            "Observed over (Ke, be): k = {} N/m, d = {}, {}",
            s.k, s.delay, s.mode
        ),
        x_label: "Ke (N/m)".into(),
        y_label: "be (N·s/m)".into(),
        xs: kes,
        ys: bes,
        cells,
        categories: categories(),
        overlays: vec![
            Overlay {
                name: "predicted boundary (Jury)".into(),
                points: upper,
                rgb: (0, 0, 0),
            },
            Overlay {
                name: String::new(),
                points: lower,
                rgb: (0, 0, 0),
            },
        ],
        markers: vec![],
    };
    for f in ["map.png", "map.svg"] {
        map.write(&out.join(f))?;
    }
    Ok(())
}

/// Writes every output and prints the summary.
pub fn write_all(out: &Path, rs: &[RunResult]) -> Result<()> {
    csv(out, rs)?;
    let (m, lines) = confusion(rs);
    let agree = rs.iter().filter(|r| r.agree == Some(true)).count();
    let disagree = rs.iter().filter(|r| r.agree == Some(false)).count();
    let replay_fail = rs.iter().filter(|r| !r.replay_holds).count();
    let count = |s: &str| rs.iter().filter(|r| r.status == s).count();
    let (undecided, incomplete, failed) =
        (count("undecided"), count("incomplete"), count("failed"));
    let mut report = vec![
        format!(
            "{} runs: {agree} agree, {disagree} disagree, {} undecided or failed; replay failed in {replay_fail}",
            rs.len(),
            rs.len() - agree - disagree
        ),
        format!(
            "outcomes (check's exit status): {} agree, {} disagree, {undecided} undecided, \
             {incomplete} incomplete (agreement counted on the ticks recorded), {failed} failed",
            count("agree"),
            count("disagree")
        ),
        String::new(),
        "confusion matrix (rows predicted, columns observed):".into(),
    ];
    report.extend(lines);
    let nd = distinct(rs.iter().map(|r| r.spec.delay as f64)).len();
    let nbe = distinct(rs.iter().map(|r| r.spec.be)).len();
    let nke = distinct(rs.iter().map(|r| r.spec.ke)).len();
    report.push(String::new());
    if nbe > 1 && nke == 1 {
        report.extend(be_d_map(out, rs)?);
        report.push(
            "map: map.png, map.svg (observed over (be, d), predicted boundary on top)".into(),
        );
    } else if nbe > 1 && nke > 1 && nd == 1 {
        ke_be_map(out, rs)?;
        report.push(
            "map: map.png, map.svg (observed over (Ke, be), predicted boundary on top)".into(),
        );
    } else {
        report.push("no map: a map needs several be values and one Ke (be, d), or several Ke and be at one d".into());
    }
    for r in rs
        .iter()
        .filter(|r| r.agree == Some(false) || r.error.is_some())
    {
        report.push(format!(
            "  run {:04} (k {}, Ke {}, be {}, d {}): predicted {} (rho {:.6}), observed {}{}",
            r.spec.index,
            r.spec.k,
            r.spec.ke,
            r.spec.be,
            r.spec.delay,
            r.predicted,
            r.rho,
            r.observed,
            r.error
                .as_ref()
                .map_or(String::new(), |e| format!(" — {e}"))
        ));
    }
    let confusion_json: BTreeMap<String, usize> = m
        .into_iter()
        .map(|((p, o), n)| (format!("{p}/{o}"), n))
        .collect();
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&serde_json::json!({
            "runs": rs.len(), "agree": agree, "disagree": disagree, "replay_failed": replay_fail,
            "undecided": undecided, "incomplete": incomplete, "failed": failed,
            "confusion": confusion_json, "report": report, "results": rs,
        }))?,
    )?;
    let text = report.join("\n");
    std::fs::write(out.join("summary.txt"), format!("{text}\n"))?;
    println!("{text}");
    println!(
        "wrote {}/{{sweep.csv,summary.txt,summary.json}}",
        out.display()
    );
    Ok(())
}
