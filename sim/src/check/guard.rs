//! The stability guard: every active axis of a config is predicted at its effective
//! delay, and the config is refused unless every axis is stable or the operator
//! allows an unstable experiment.

use crate::netloop::LoopConfig;
use crate::plant::Axis;
use crate::predict::{predict, PredictError};
use crate::stability::Verdict;

/// Why the guard refused a config.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GuardError {
    /// The prediction itself failed (invalid config).
    #[error(transparent)]
    Predict(#[from] PredictError),
    /// Some active axis is not predicted stable.
    #[error(
        "refusing the session config: {0}. A person would hold a device driven by an \
         unstable loop; pass --allow-unstable to run it as an experiment (the recording is marked)"
    )]
    NotStable(String),
}

/// The guard's note for an accepted config.
#[derive(Debug, Clone, PartialEq)]
pub struct GuardNote {
    /// What was predicted, per active axis (recorded in each `session.json`).
    pub text: String,
    /// True when some axis is not stable (hosted only because it was allowed).
    pub unstable: bool,
}

/// Applies the guard to `cfg` (its prediction config: effective delays).
pub fn stability_guard(cfg: &LoopConfig, allow_unstable: bool) -> Result<GuardNote, GuardError> {
    let pcfg = cfg.prediction_config();
    let mut parts = Vec::new();
    let mut all_stable = true;
    for axis in Axis::ALL.into_iter().filter(|a| pcfg.axes[a.index()]) {
        let p = predict(&pcfg, axis)?;
        all_stable &= p.verdict == Verdict::Stable;
        let tag = if pcfg.axes.iter().filter(|&&a| a).count() > 1 || axis != Axis::X {
            format!("{} axis: ", axis.suffix())
        } else {
            String::new()
        };
        // With force-path delays (issue #14) the loop is named by its delays too.
        let fp = if pcfg.has_force_path_delay() {
            format!(
                " with uplink {:?}, downlink {:?} ticks (cross paths {:?})",
                pcfg.uplink,
                pcfg.downlink,
                pcfg.cross_delays()
            )
        } else {
            String::new()
        };
        parts.push(format!(
            "{tag}predicted {} at d = {}{fp} (rho = {:.8}; decided by {:?}: {})",
            p.verdict, pcfg.delays[0], p.max_root_modulus, p.decision.method, p.decision.reason
        ));
    }
    let what = parts.join("; ");
    if all_stable {
        return Ok(GuardNote {
            text: what,
            unstable: false,
        });
    }
    if !allow_unstable {
        return Err(GuardError::NotStable(what));
    }
    Ok(GuardNote {
        text: format!("{what}; hosted with --allow-unstable"),
        unstable: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::PlantSpec;

    fn cfg(be: f64, axes: [bool; 3]) -> LoopConfig {
        let mut c =
            LoopConfig::symmetric(PlantSpec::Thesis(Axis::X), 0.01, 1, 1.0, be, 30.0, 0.0, 1.0);
        c.axes = axes;
        c
    }

    #[test]
    fn stable_passes_unstable_is_refused_unless_allowed() {
        let ok = stability_guard(&cfg(14.8, [true, false, false]), false).unwrap();
        assert!(
            !ok.unstable && ok.text.contains("predicted stable"),
            "{ok:?}"
        );
        let e = stability_guard(&cfg(15.0, [true, false, false]), false).unwrap_err();
        assert!(e.to_string().contains("predicted unstable"), "{e}");
        let n = stability_guard(&cfg(15.0, [true, false, false]), true).unwrap();
        assert!(n.unstable && n.text.contains("--allow-unstable"));
    }

    #[test]
    fn every_active_axis_is_guarded() {
        let n = stability_guard(&cfg(14.8, [true, true, true]), true).unwrap();
        for a in ["x axis", "y axis", "z axis"] {
            assert!(n.text.contains(a), "{}", n.text);
        }
    }
}
