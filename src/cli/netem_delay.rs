//! The force-path delays a netem run makes (issue #14): uplink u_i and downlink w_i
//! in ticks from the mean netem delay of each client's direction, rounded to whole
//! periods, with the jitter stated. `run` writes them to `force_path.json` in the run
//! directory before the run starts, and `check` predicts with them.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The file in a run directory.
pub const FILE: &str = "force_path.json";

/// Uplink/downlink delays derived from netem specs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ForcePath {
    /// u_i, ticks.
    pub uplink: [usize; 2],
    /// w_i, ticks.
    pub downlink: [usize; 2],
    /// How they were derived (mean delays, jitter).
    pub note: String,
}

/// Mean delay in ticks of one netem spec, and its description.
fn ticks_of(spec: Option<&str>, period_s: f64) -> Result<(usize, String)> {
    let Some(s) = spec else {
        return Ok((0, "none".into()));
    };
    let c: netem::NetemConfig = s.parse().map_err(|e| anyhow::anyhow!("netem '{s}': {e}"))?;
    let Some(d) = c.delay else {
        return Ok((0, format!("'{s}': no delay")));
    };
    let lat = d.latency.to_ns(c.tick_ns) as f64 * 1e-9;
    let jit = d.jitter.to_ns(c.tick_ns) as f64 * 1e-9;
    let ticks = (lat / period_s).round();
    anyhow::ensure!(
        ticks <= sim::netloop::config::MAX_DELAY_TICKS as f64,
        "netem '{s}': mean delay {lat} s is beyond the supported delay"
    );
    Ok((
        ticks as usize,
        format!(
            "mean {:.3} ms = {ticks} ticks{}",
            lat * 1e3,
            if jit > 0.0 {
                format!(
                    ", jitter {:.3} ms (not modelled: the prediction is for the mean)",
                    jit * 1e3
                )
            } else {
                String::new()
            }
        ),
    ))
}

/// From `specs[user] = [up, down]`; None when no spec adds delay.
pub fn from_netem(specs: [[Option<&str>; 2]; 2], period_s: f64) -> Result<Option<ForcePath>> {
    let mut fp = ForcePath {
        uplink: [0, 0],
        downlink: [0, 0],
        note: String::new(),
    };
    let mut notes = Vec::new();
    for (u, [up, down]) in specs.iter().enumerate() {
        let (tu, nu) = ticks_of(*up, period_s)?;
        let (td, nd) = ticks_of(*down, period_s)?;
        fp.uplink[u] = tu;
        fp.downlink[u] = td;
        notes.push(format!("user {}: uplink {nu}, downlink {nd}", u + 1));
    }
    fp.note = notes.join("; ");
    Ok((fp.uplink != [0, 0] || fp.downlink != [0, 0]).then_some(fp))
}

/// `pcfg` with the force-path delays recorded in `dir` (if any), and a note.
pub fn apply_recorded(
    dir: &Path,
    mut pcfg: sim::netloop::LoopConfig,
) -> Result<(sim::netloop::LoopConfig, Option<String>)> {
    let p = dir.join(FILE);
    if !p.exists() {
        return Ok((pcfg, None));
    }
    let fp: ForcePath = serde_json::from_str(
        &std::fs::read_to_string(&p).with_context(|| format!("read {}", p.display()))?,
    )
    .with_context(|| format!("{}: not a force path", p.display()))?;
    pcfg.uplink = fp.uplink;
    pcfg.downlink = fp.downlink;
    pcfg.jitter = None;
    pcfg.validate().context("force_path.json")?;
    Ok((
        pcfg,
        Some(format!(
            "predicted with the netem force path (uplink {:?}, downlink {:?} ticks; {})",
            fp.uplink, fp.downlink, fp.note
        )),
    ))
}

/// `run`'s prediction of a netem run, before it starts: the force path from the
/// netem specs (user 2's own flags override), printed and written to [`FILE`] so
/// that `check` holds the run against it. Nothing when netem adds no delay.
pub fn predict_before_run(
    a: &super::run::RunArgs,
    s: &super::session_args::SessionParams,
    dir: &Path,
) -> Result<()> {
    let specs = [
        [a.netem_up.as_deref(), a.netem_down.as_deref()],
        [
            a.netem_up2.as_deref().or(a.netem_up.as_deref()),
            a.netem_down2.as_deref().or(a.netem_down.as_deref()),
        ],
    ];
    let Some(fp) = from_netem(specs, s.lp.period)? else {
        return Ok(());
    };
    let (pcfg, note) = {
        let base = s.loop_config()?.prediction_config();
        let mut c = base.clone();
        c.uplink = fp.uplink;
        c.downlink = fp.downlink;
        c.jitter = None;
        c.validate().context("netem force path")?;
        (c, fp.note.clone())
    };
    let p = sim::predict::predict(&pcfg, sim::plant::Axis::X)?;
    println!(
        "netem prediction (before the run): {} (rho = {:.8}) for cross paths {:?} ticks, uplink {:?}, downlink {:?}; {note}",
        p.verdict,
        p.max_root_modulus,
        pcfg.cross_delays(),
        fp.uplink,
        fp.downlink
    );
    std::fs::write(dir.join(FILE), serde_json::to_string_pretty(&fp)?)
        .with_context(|| format!("write {}", dir.join(FILE).display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_from_specs() {
        let fp = from_netem(
            [
                [Some("delay 5ms"), Some("delay 5ms 1ms")],
                [None, Some("delay 2ticks tick 1ms")],
            ],
            0.001,
        )
        .unwrap()
        .unwrap();
        assert_eq!(fp.uplink, [5, 0]);
        assert_eq!(fp.downlink, [5, 2]);
        assert!(fp.note.contains("jitter 1.000 ms"), "{}", fp.note);
        assert_eq!(
            from_netem([[None, Some("loss 1%")], [None, None]], 0.001).unwrap(),
            None
        );
        assert!(from_netem([[Some("delay 5s"), None], [None, None]], 0.001).is_err());
    }
}
