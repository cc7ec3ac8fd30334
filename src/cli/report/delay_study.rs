//! The run report's delay-study sections (issue #16): how the run ended, the netem
//! specs with the statistics measured from their event logs, the ages of the remote
//! velocity and of the VE force over time, the passivity-observer energy, and the
//! prediction at the delays that were realized beside the nominal one.

use super::html::Page;
use anyhow::Result;
use plot::{LineChart, Panel, Series};
use sim::netloop::record::UserRow;
use sim::netloop::LoopConfig;
use std::path::Path;

/// "Stop reason": the server's end reason and the check's completeness reasons.
pub fn stop_reason(page: &mut Page, dir: &Path, o: &crate::cli::check::CheckOutcome) {
    page.section("Stop reason");
    let end = std::fs::read_to_string(dir.join("session.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    page.para(&match end {
        Some(v) => format!(
            "The server ended the session: {} ({}), after {} VE ticks.",
            v["end_reason"].as_str().unwrap_or("?"),
            v["end_text"].as_str().unwrap_or(""),
            v["ve_ticks"].as_u64().map_or("?".into(), |t| t.to_string())
        ),
        None => "No session.json: how the server ended the session is unknown.".into(),
    });
    page.para(&if o.complete {
        "Complete: every file holds the planned ticks.".to_string()
    } else {
        format!("Incomplete: {}", o.completeness.reasons.join("; "))
    });
}

/// Per direction of one user's netem log: packets delayed, their delays, and the
/// drops, duplicates, reorders and corruptions.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct LinkStats {
    /// Delay of every delayed packet, ms.
    pub delays_ms: Vec<f64>,
    /// Dropped packets (every reason).
    pub dropped: u64,
    /// Duplicated packets.
    pub duplicated: u64,
    /// Reordered packets.
    pub reordered: u64,
    /// Corrupted packets.
    pub corrupted: u64,
}

/// Parses a netem event log (`DIR AT_NS ID[d] WHAT ...` per line, DIR `up` or `down`);
/// returns `[up, down]`. Lines it does not know are skipped.
pub fn parse_log(text: &str) -> [LinkStats; 2] {
    let mut s = [LinkStats::default(), LinkStats::default()];
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        let i = match f.first() {
            Some(&"up") => 0,
            Some(&"down") => 1,
            _ => continue,
        };
        match (f.get(3), f.get(4)) {
            (Some(&"delay"), Some(ns)) => {
                if let Ok(ns) = ns.parse::<f64>() {
                    s[i].delays_ms.push(ns * 1e-6);
                }
            }
            (Some(&"drop"), _) => s[i].dropped += 1,
            (Some(&"duplicate"), _) => s[i].duplicated += 1,
            (Some(&"reorder"), _) => s[i].reordered += 1,
            (Some(&"corrupt"), _) => s[i].corrupted += 1,
            _ => {}
        }
    }
    s
}

fn describe(l: &LinkStats) -> String {
    let mut d = l.delays_ms.clone();
    d.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let q = |p: f64| d[((d.len() - 1) as f64 * p).round() as usize];
    format!(
        "{} delayed{}; {} dropped, {} duplicated, {} reordered, {} corrupted",
        d.len(),
        if d.is_empty() {
            String::new()
        } else {
            format!(
                " (mean {:.3} ms, p50 {:.3}, p99 {:.3}, max {:.3})",
                d.iter().sum::<f64>() / d.len() as f64,
                q(0.5),
                q(0.99),
                d[d.len() - 1]
            )
        },
        l.dropped,
        l.duplicated,
        l.reordered,
        l.corrupted
    )
}

/// "Network impairment": the specs `run` recorded (`netem.json`) and each user's
/// measured link statistics from `netem-userN.log`.
pub fn netem(page: &mut Page, dir: &Path) {
    page.section("Network impairment");
    let spec = std::fs::read_to_string(dir.join(crate::cli::run::NETEM_FILE))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    let mut lines = Vec::new();
    match &spec {
        Some(v) => {
            for u in ["user1", "user2"] {
                lines.push(format!(
                    "{u}: uplink \"{}\", downlink \"{}\"",
                    v[u]["up"].as_str().unwrap_or("none"),
                    v[u]["down"].as_str().unwrap_or("none")
                ));
            }
            lines.push(format!("base seed {}", v["seed"]));
            lines.push(match v["via"].as_str() {
                Some("proxy") => "impaired by standalone netem proxies (run --via-proxy)".into(),
                _ => "impaired inside the clients".to_string(),
            });
        }
        None => lines.push("no netem impairment recorded (no netem.json)".into()),
    }
    for u in [1, 2] {
        // The proxy's own statistics at exit (received, sent, drops, delay percentiles).
        if let Ok(t) = std::fs::read_to_string(dir.join(format!("netem-user{u}.txt"))) {
            for l in t.lines() {
                lines.push(format!("user {u} proxy: {l}"));
            }
        }
        if let Ok(t) = std::fs::read_to_string(dir.join(format!("netem-user{u}.log"))) {
            let [up, down] = parse_log(&t);
            lines.push(format!("user {u} measured uplink: {}", describe(&up)));
            lines.push(format!("user {u} measured downlink: {}", describe(&down)));
        }
    }
    page.pre(&lines.join("\n"));
}

/// "Ages over time": the age of the remote velocity and of the VE force each tick
/// used, per user, ticks.
pub fn ages_chart(u1: &[UserRow], u2: &[UserRow]) -> LineChart {
    let age = |rows: &[UserRow], f: &dyn Fn(&UserRow) -> Option<u64>| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| f(r).map(|t| (r.t_s, r.tick.saturating_sub(t) as f64)))
            .collect()
    };
    LineChart {
        title: "Ages of the samples each tick used".into(),
        x_label: "t (s)".into(),
        panels: vec![
            Panel {
                y_label: "remote velocity age (ticks)".into(),
                series: vec![
                    Series {
                        name: "user 1".into(),
                        points: age(u1, &|r| r.xj_tick),
                    },
                    Series {
                        name: "user 2".into(),
                        points: age(u2, &|r| r.xj_tick),
                    },
                ],
            },
            Panel {
                y_label: "VE force age (ticks)".into(),
                series: vec![
                    Series {
                        name: "user 1".into(),
                        points: age(u1, &|r| r.c_tick),
                    },
                    Series {
                        name: "user 2".into(),
                        points: age(u2, &|r| r.c_tick),
                    },
                ],
            },
        ],
    }
}

/// "Passivity observer": each user's observed energy (thesis (1-8)), J.
pub fn po_chart(u1: &[UserRow], u2: &[UserRow]) -> LineChart {
    let e = |rows: &[UserRow]| rows.iter().map(|r| (r.t_s, r.po_energy_j)).collect();
    LineChart {
        title: "Passivity-observer energy (negative: the loop generated energy)".into(),
        x_label: "t (s)".into(),
        panels: vec![Panel {
            y_label: "energy (J)".into(),
            series: vec![
                Series {
                    name: "user 1".into(),
                    points: e(u1),
                },
                Series {
                    name: "user 2".into(),
                    points: e(u2),
                },
            ],
        }],
    }
}

/// The loop at the realized delays: the most common remote-velocity age of each
/// user taken as that user's cross-path delay (the force path of the prediction kept;
/// its relay part `delays` is what remains, at least 1). A reading, not the thesis's:
/// the thesis predicts at one constant delay; a real-time run has a distribution of
/// ages, and its mode is the delay most ticks ran at.
pub fn realized_config(pcfg: &LoopConfig, modal_ages: [Option<u64>; 2]) -> Option<LoopConfig> {
    let mut c = pcfg.clone();
    for (u, m) in modal_ages.iter().enumerate() {
        let m = (*m)? as usize;
        let path = if u == 0 {
            c.uplink[1] + c.downlink[0]
        } else {
            c.uplink[0] + c.downlink[1]
        };
        c.delays[u] = m.saturating_sub(path).max(1);
    }
    c.validate().ok()?;
    Some(c)
}

/// "Prediction at the realized delays", beside the nominal one.
pub fn realized_prediction(
    page: &mut Page,
    pcfg: &LoopConfig,
    o: &crate::cli::check::CheckOutcome,
) -> Result<()> {
    page.section("Prediction at the realized delays");
    let modal: Vec<Option<u64>> = o.effective_delay.iter().map(|e| e.modal_age()).collect();
    let nominal = sim::predict::predict(pcfg, sim::plant::Axis::X)?;
    let mut lines = vec![format!(
        "nominal: cross paths {:?} ticks: {} (rho = {:.8})",
        pcfg.cross_delays(),
        nominal.verdict,
        nominal.max_root_modulus
    )];
    match realized_config(pcfg, [modal[0], modal[1]]) {
        Some(c) => {
            let p = sim::predict::predict(&c, sim::plant::Axis::X)?;
            lines.push(format!(
                "realized (most common remote-velocity age per user {:?}): cross paths {:?} \
                 ticks: {} (rho = {:.8})",
                modal,
                c.cross_delays(),
                p.verdict,
                p.max_root_modulus
            ));
        }
        None => lines.push("realized: no remote-velocity age recorded".into()),
    }
    page.pre(&lines.join("\n"));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn netem_logs_are_counted_per_direction() {
        let log = "client 0 127.0.0.1:5\nup 1000 1 delay 2000000\nup 2000 2 drop random\n\
                   down 3000 3d duplicate\ndown 4000 4 delay 4000000\ndown 5000 5 reorder\n";
        let [up, down] = parse_log(log);
        assert_eq!(up.delays_ms, vec![2.0]);
        assert_eq!(up.dropped, 1);
        assert_eq!((down.duplicated, down.reordered), (1, 1));
        assert_eq!(down.delays_ms, vec![4.0]);
        assert!(describe(&down).contains("mean 4.000 ms"));
    }

    #[test]
    fn the_realized_loop_takes_the_modal_ages() {
        let c = LoopConfig::symmetric(
            sim::plant::PlantSpec::Thesis(sim::plant::Axis::X),
            0.001,
            1,
            1300.0,
            33.0,
            10.0,
            0.0,
            1.0,
        );
        let r = realized_config(&c, [Some(4), Some(2)]).unwrap();
        assert_eq!(r.cross_delays(), [4, 2]);
        assert!(realized_config(&c, [None, Some(2)]).is_none());
    }
}
