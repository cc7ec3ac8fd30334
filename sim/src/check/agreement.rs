//! The agreement rule and the outcome of a check, with its exit code.
//!
//! Per active axis the predicted verdict is compared with the observed class:
//! stable + converging and unstable + diverging agree; stable + diverging and
//! unstable + converging disagree; a marginal prediction or an undecided
//! observation is *undecided* (never agreement). The run agrees only when every
//! active axis agrees; it disagrees when any axis disagrees.
//!
//! The outcome, in order of precedence: the replay fails (the recording is not what
//! the model computes), the run is incomplete, the verdicts disagree, undecided,
//! agree. [`CheckStatus::exit_code`] gives each its own exit code.

use super::classify::Observed;
use crate::stability::Verdict;
use serde::{Deserialize, Serialize};

/// The outcome of a check (or of `run`), each with its own exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckStatus {
    /// Complete, the replay holds, every active axis agrees: exit 0.
    Agree,
    /// The replay does not reproduce the recording: exit 1.
    ReplayFails,
    /// Some axis's observation contradicts its prediction: exit 1.
    Disagree,
    /// A marginal prediction or an undecided observation on some axis: exit 3.
    Undecided,
    /// The run did not record its planned length or did not end normally: exit 4.
    Incomplete,
    /// (`run` only) a spawned process ended with an error or was killed: exit 5.
    ProcessFailed,
}

impl CheckStatus {
    /// The process exit code (2 is every command's code for an error).
    pub fn exit_code(self) -> u8 {
        match self {
            CheckStatus::Agree => 0,
            CheckStatus::ReplayFails | CheckStatus::Disagree => 1,
            CheckStatus::Undecided => 3,
            CheckStatus::Incomplete => 4,
            CheckStatus::ProcessFailed => 5,
        }
    }
}

impl std::fmt::Display for CheckStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CheckStatus::Agree => "agree",
            CheckStatus::ReplayFails => "replay fails",
            CheckStatus::Disagree => "disagree",
            CheckStatus::Undecided => "undecided",
            CheckStatus::Incomplete => "incomplete",
            CheckStatus::ProcessFailed => "process failed",
        })
    }
}

/// Agreement of one axis: Some(true) agree, Some(false) disagree, None undecided.
pub fn axis_agrees(predicted: Verdict, observed: Observed) -> Option<bool> {
    match (predicted, observed) {
        (Verdict::Marginal, _) | (_, Observed::Undecided) => None,
        (Verdict::Stable, Observed::Converging) | (Verdict::Unstable, Observed::Diverging) => {
            Some(true)
        }
        (Verdict::Stable, Observed::Diverging) | (Verdict::Unstable, Observed::Converging) => {
            Some(false)
        }
    }
}

/// Realized ρ within this distance of 1 says nothing about the class (a marginal loop).
pub const REALIZED_MARGINAL_TOL: f64 = 1e-6;

/// Whether the observed class is consistent with the realized rate ρ_r of the loop
/// that ran ([`super::realized`]): converging with ρ_r < 1, diverging with ρ_r > 1.
/// None when either says nothing (undecided class, ρ_r within
/// [`REALIZED_MARGINAL_TOL`] of 1, or no realized rate).
pub fn realized_consistent(realized_rho: Option<f64>, observed: Observed) -> Option<bool> {
    let r = realized_rho.filter(|r| r.is_finite())?;
    if (r - 1.0).abs() <= REALIZED_MARGINAL_TOL {
        return None;
    }
    match observed {
        Observed::Undecided => None,
        Observed::Converging => Some(r < 1.0),
        Observed::Diverging => Some(r > 1.0),
    }
}

/// Agreement of one axis with the realized rate: the verdicts agree
/// ([`axis_agrees`]) *and* the observation is consistent with the loop that ran
/// ([`realized_consistent`]). An observation that matches the prediction but
/// contradicts the realized loop is a disagreement: the replayed loop says the
/// recording should have done otherwise.
pub fn axis_agrees_realized(
    predicted: Verdict,
    realized_rho: Option<f64>,
    observed: Observed,
) -> Option<bool> {
    match (
        axis_agrees(predicted, observed),
        realized_consistent(realized_rho, observed),
    ) {
        (Some(true), Some(false)) => Some(false),
        (a, _) => a,
    }
}

/// [`axis_agrees_realized`], and the observed rate held against the exact realized
/// one ([`super::rate_tolerance`]): an agreement whose observed rate is not
/// consistent with the loop that ran (a slower decay or a faster growth than its
/// slowest mode allows) is a disagreement. `realized_rho` must be the exact
/// (time-invariant) rate or None.
pub fn axis_agrees_with_rates(
    predicted: Verdict,
    realized_rho: Option<f64>,
    observed: Observed,
    observed_rho: Option<f64>,
) -> Option<bool> {
    let a = axis_agrees_realized(predicted, realized_rho, observed);
    match super::rate_tolerance::rate_check(realized_rho, observed_rho) {
        Some(c) if a == Some(true) && !c.consistent => Some(false),
        _ => a,
    }
}

/// Applies per-axis agreements that the realized rate may have turned into a
/// disagreement ([`axis_agrees_realized`]) to a [`judge`]ment, with `judge`'s
/// precedence: a disagreement outranks undecided and agree, never a failed replay or
/// an incomplete run.
pub fn overrule_by_realized(j: Judgement, axis_agree: &[Option<bool>]) -> Judgement {
    let disagree = axis_agree.contains(&Some(false));
    match j.status {
        CheckStatus::Agree | CheckStatus::Undecided if disagree => Judgement {
            agree: Some(false),
            status: CheckStatus::Disagree,
        },
        _ => j,
    }
}

/// The judgement of a whole run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Judgement {
    /// Whether prediction and observation agree over all active axes (None:
    /// undecided on some axis and no axis disagrees).
    pub agree: Option<bool>,
    /// The outcome (see module docs).
    pub status: CheckStatus,
}

/// Judges a run from its per-axis (prediction, observation) pairs, the replay and
/// the completeness verdict.
pub fn judge(axes: &[(Verdict, Observed)], replay_holds: bool, complete: bool) -> Judgement {
    let per: Vec<Option<bool>> = axes.iter().map(|&(p, o)| axis_agrees(p, o)).collect();
    let agree = if axes.is_empty() || per.iter().any(|a| a.is_none()) {
        if per.contains(&Some(false)) {
            Some(false)
        } else {
            None
        }
    } else {
        Some(per.iter().all(|a| *a == Some(true)))
    };
    let status = if !replay_holds {
        CheckStatus::ReplayFails
    } else if !complete {
        CheckStatus::Incomplete
    } else {
        match agree {
            Some(false) => CheckStatus::Disagree,
            None => CheckStatus::Undecided,
            Some(true) => CheckStatus::Agree,
        }
    };
    Judgement { agree, status }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Observed::*;
    use Verdict::*;

    #[test]
    fn axis_rule_covers_every_pair() {
        assert_eq!(axis_agrees(Stable, Converging), Some(true));
        assert_eq!(axis_agrees(Unstable, Diverging), Some(true));
        assert_eq!(axis_agrees(Stable, Diverging), Some(false));
        assert_eq!(axis_agrees(Unstable, Converging), Some(false));
        assert_eq!(axis_agrees(Stable, Undecided), None);
        assert_eq!(axis_agrees(Marginal, Converging), None);
        assert_eq!(axis_agrees(Marginal, Diverging), None);
    }

    #[test]
    fn every_status_is_reachable_with_its_code() {
        let ok = [(Stable, Converging)];
        assert_eq!(judge(&ok, true, true).status, CheckStatus::Agree);
        assert_eq!(judge(&ok, true, true).status.exit_code(), 0);
        assert_eq!(judge(&ok, false, true).status, CheckStatus::ReplayFails);
        assert_eq!(judge(&ok, false, false).status.exit_code(), 1);
        assert_eq!(judge(&ok, true, false).status, CheckStatus::Incomplete);
        assert_eq!(judge(&ok, true, false).status.exit_code(), 4);
        let bad = [(Stable, Diverging)];
        assert_eq!(judge(&bad, true, true).status, CheckStatus::Disagree);
        assert_eq!(judge(&bad, true, true).agree, Some(false));
        let und = [(Marginal, Converging)];
        assert_eq!(judge(&und, true, true).status, CheckStatus::Undecided);
        assert_eq!(judge(&und, true, true).status.exit_code(), 3);
        assert_eq!(judge(&[], true, true).status, CheckStatus::Undecided);
    }

    #[test]
    fn all_axes_must_agree_and_one_disagreeing_axis_disagrees() {
        let x_ok_y_bad = [(Stable, Converging), (Stable, Diverging)];
        assert_eq!(judge(&x_ok_y_bad, true, true).agree, Some(false));
        let x_ok_y_und = [(Stable, Converging), (Stable, Undecided)];
        assert_eq!(judge(&x_ok_y_und, true, true).agree, None);
        let und_and_bad = [(Stable, Undecided), (Unstable, Converging)];
        assert_eq!(judge(&und_and_bad, true, true).agree, Some(false));
        let all = [(Stable, Converging), (Unstable, Diverging)];
        assert_eq!(judge(&all, true, true).agree, Some(true));
    }

    #[test]
    fn the_realized_rate_can_overrule_an_agreement() {
        use Observed::*;
        // Consistent: agreement stands.
        assert_eq!(
            axis_agrees_realized(Verdict::Stable, Some(0.99), Converging),
            Some(true)
        );
        assert_eq!(
            axis_agrees_realized(Verdict::Unstable, Some(1.01), Diverging),
            Some(true)
        );
        // The loop that ran grows, yet the recording was called converging: no.
        assert_eq!(
            axis_agrees_realized(Verdict::Stable, Some(1.01), Converging),
            Some(false)
        );
        assert_eq!(
            axis_agrees_realized(Verdict::Unstable, Some(0.99), Diverging),
            Some(false)
        );
        // A marginal or missing realized rate leaves the verdict pair to decide.
        assert_eq!(
            axis_agrees_realized(Verdict::Stable, Some(1.0 + 1e-7), Converging),
            Some(true)
        );
        assert_eq!(
            axis_agrees_realized(Verdict::Stable, None, Diverging),
            Some(false)
        );
        assert_eq!(
            axis_agrees_realized(Verdict::Stable, Some(0.99), Undecided),
            None
        );
        assert_eq!(realized_consistent(Some(f64::NAN), Converging), None);
    }

    #[test]
    fn an_inconsistent_observed_rate_turns_agreement_into_disagreement() {
        use Observed::*;
        let r = Some(0.99);
        // Matching, or faster: the agreement stands.
        assert_eq!(
            axis_agrees_with_rates(Verdict::Stable, r, Converging, Some(0.99)),
            Some(true)
        );
        assert_eq!(
            axis_agrees_with_rates(Verdict::Stable, r, Converging, Some(0.95)),
            Some(true)
        );
        // Decaying five times slower than the loop that ran can: no.
        assert_eq!(
            axis_agrees_with_rates(Verdict::Stable, r, Converging, Some(0.99f64.powf(0.2))),
            Some(false)
        );
        // No exact realized rate or no fit: the verdict pair decides.
        assert_eq!(
            axis_agrees_with_rates(Verdict::Stable, None, Converging, Some(0.9999)),
            Some(true)
        );
        assert_eq!(
            axis_agrees_with_rates(Verdict::Stable, r, Converging, None),
            Some(true)
        );
        // Never turns a disagreement or undecided into agreement.
        assert_eq!(
            axis_agrees_with_rates(Verdict::Stable, r, Diverging, Some(0.99)),
            Some(false)
        );
        assert_eq!(
            axis_agrees_with_rates(Verdict::Marginal, r, Converging, Some(0.99)),
            None
        );
    }

    #[test]
    fn a_realized_disagreement_outranks_agree_and_undecided_only() {
        let agree = Judgement {
            agree: Some(true),
            status: CheckStatus::Agree,
        };
        let undecided = Judgement {
            agree: None,
            status: CheckStatus::Undecided,
        };
        let incomplete = Judgement {
            agree: Some(true),
            status: CheckStatus::Incomplete,
        };
        let d = overrule_by_realized(agree, &[Some(true), Some(false)]);
        assert_eq!(d.status, CheckStatus::Disagree);
        assert_eq!(d.agree, Some(false));
        let d = overrule_by_realized(undecided, &[None, Some(false)]);
        assert_eq!(d.status, CheckStatus::Disagree);
        assert_eq!(overrule_by_realized(incomplete, &[Some(false)]), incomplete);
        // No disagreeing axis: the judgement stands.
        assert_eq!(overrule_by_realized(agree, &[Some(true), None]), agree);
        assert_eq!(overrule_by_realized(undecided, &[None]), undecided);
    }
}
