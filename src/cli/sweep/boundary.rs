//! Boundary statements along one axis of a sweep: where the prediction changes
//! (Jury, found by scanning and bisection), where the observation changes (between
//! adjacent values that ran), and whether the two match. A boundary is stated only
//! where a verdict actually changes, in whichever direction it changes; a row with
//! no change on either side says so instead of claiming a bracket.

/// What the runs of one grid value showed (its repeats and seeds folded).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellClass {
    /// Every decided run converged.
    Converging,
    /// Every decided run diverged.
    Diverging,
    /// Some decided runs converged, others diverged.
    Mixed,
    /// No run decided (undecided ones only).
    Undecided,
    /// Every run failed.
    Failed,
    /// No run had this value (an uneven grid).
    NotRun,
}

impl CellClass {
    /// Folds the observed classes of one value's runs.
    pub fn fold<'a>(observed: impl Iterator<Item = &'a str>) -> CellClass {
        let (mut n, mut conv, mut div, mut und) = (0, 0, 0, 0);
        for o in observed {
            n += 1;
            match o {
                "converging" => conv += 1,
                "diverging" => div += 1,
                "undecided" => und += 1,
                _ => {}
            }
        }
        match (n, conv, div, und) {
            (0, ..) => CellClass::NotRun,
            (_, c, d, _) if c > 0 && d > 0 => CellClass::Mixed,
            (_, c, _, _) if c > 0 => CellClass::Converging,
            (_, _, d, _) if d > 0 => CellClass::Diverging,
            (_, _, _, u) if u > 0 => CellClass::Undecided,
            _ => CellClass::Failed,
        }
    }

    /// Its name in the summary and on the map.
    pub fn name(self) -> &'static str {
        match self {
            CellClass::Converging => "converging",
            CellClass::Diverging => "diverging",
            CellClass::Mixed => "mixed",
            CellClass::Undecided => "undecided",
            CellClass::Failed => "failed",
            CellClass::NotRun => "not run",
        }
    }

    fn decided(self) -> bool {
        matches!(
            self,
            CellClass::Converging | CellClass::Diverging | CellClass::Mixed
        )
    }
}

/// A predicted boundary: the verdict changes at `at`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Where (a delay crossing lies halfway between two whole ticks).
    pub at: f64,
    /// Stable just below `at` (else stable just above).
    pub stable_below: bool,
}

/// An observed change between two adjacent decided values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Change {
    /// The lower value and its class.
    pub from: (f64, CellClass),
    /// The upper value and its class.
    pub to: (f64, CellClass),
}

/// The predicted crossings over `lo..=hi`: `stable(x)` is the Jury verdict there
/// (None: no prediction). A delay axis (`whole`) is scanned tick by tick; any other
/// by 400 steps, each change refined by bisection to 1e-6.
pub fn predicted(
    stable: &dyn Fn(f64) -> Option<bool>,
    lo: f64,
    hi: f64,
    whole: bool,
) -> Vec<Crossing> {
    let mut out = Vec::new();
    if hi <= lo {
        return out;
    }
    if whole {
        let (a, b) = (lo.ceil() as i64, hi.floor() as i64);
        let mut prev = stable(a as f64);
        for d in a + 1..=b {
            let v = stable(d as f64);
            if let (Some(p), Some(q)) = (prev, v) {
                if p != q {
                    out.push(Crossing {
                        at: d as f64 - 0.5,
                        stable_below: p,
                    });
                }
            }
            prev = v;
        }
        return out;
    }
    let n = 400;
    let step = (hi - lo) / n as f64;
    let mut prev = stable(lo);
    for i in 1..=n {
        let x = lo + step * i as f64;
        let v = stable(x);
        if let (Some(p), Some(q)) = (prev, v) {
            if p != q {
                let (mut l, mut h) = (x - step, x);
                while h - l > 1e-6 {
                    let m = 0.5 * (l + h);
                    if stable(m) == Some(p) {
                        l = m;
                    } else {
                        h = m;
                    }
                }
                out.push(Crossing {
                    at: 0.5 * (l + h),
                    stable_below: p,
                });
            }
        }
        prev = v;
    }
    out
}

/// The observed changes along a row sorted by x (undecided, failed and not-run values
/// are skipped: a change is between two adjacent decided values).
pub fn observed(row: &[(f64, CellClass)]) -> Vec<Change> {
    let decided: Vec<(f64, CellClass)> = row.iter().copied().filter(|(_, c)| c.decided()).collect();
    decided
        .windows(2)
        .filter(|w| w[0].1 != w[1].1)
        .map(|w| Change {
            from: w[0],
            to: w[1],
        })
        .collect()
}

/// Whether the observation matches the prediction along the row: the same number
/// of changes, each predicted crossing strictly between the two values of its
/// observed change, in the same direction (stable below ↔ converging below), and no
/// mixed value in a change. With no change on either side, whether the decided
/// values are all of the predicted class (`stable_throughout`). None: nothing
/// decided.
pub fn matches(
    pred: &[Crossing],
    obs: &[Change],
    row: &[(f64, CellClass)],
    stable_throughout: Option<bool>,
) -> Option<bool> {
    if pred.is_empty() && obs.is_empty() {
        let want = match stable_throughout? {
            true => CellClass::Converging,
            false => CellClass::Diverging,
        };
        let decided: Vec<CellClass> = row.iter().map(|r| r.1).filter(|c| c.decided()).collect();
        if decided.is_empty() {
            return None;
        }
        return Some(decided.iter().all(|c| *c == want));
    }
    Some(
        pred.len() == obs.len()
            && pred.iter().zip(obs).all(|(p, o)| {
                o.from.0 < p.at
                    && p.at < o.to.0
                    && o.from.1 != CellClass::Mixed
                    && o.to.1 != CellClass::Mixed
                    && p.stable_below == (o.from.1 == CellClass::Converging)
            }),
    )
}

/// One row's statement: the predicted boundary, the observed change, and whether
/// they match. `axis` is the axis name (`be`, `d`, ...).
pub fn statement(
    axis: &str,
    pred: &[Crossing],
    obs: &[Change],
    row: &[(f64, CellClass)],
    stable_throughout: Option<bool>,
) -> String {
    let (lo, hi) = (
        row.first().map_or(f64::NAN, |r| r.0),
        row.last().map_or(f64::NAN, |r| r.0),
    );
    let verdict = matches(pred, obs, row, stable_throughout);
    if pred.is_empty() && obs.is_empty() {
        let p = match stable_throughout {
            Some(true) => "stable",
            Some(false) => "unstable",
            None => "not predicted",
        };
        let decided: Vec<CellClass> = row.iter().map(|r| r.1).filter(|c| c.decided()).collect();
        let o = match decided.first() {
            None => "nothing decided".to_string(),
            Some(c) => format!("observed {} throughout", c.name()),
        };
        return format!(
            "no boundary in {axis} = {lo}..{hi}: predicted {p} throughout, {o}{}",
            match verdict {
                Some(true) => " — they agree",
                Some(false) => " — they DISAGREE (see the runs)",
                None => "",
            }
        );
    }
    let p = if pred.is_empty() {
        format!(
            "predicted {} throughout",
            match stable_throughout {
                Some(true) => "stable",
                Some(false) => "unstable",
                None => "nothing",
            }
        )
    } else {
        format!(
            "predicted boundary at {axis} = {}",
            pred.iter()
                .map(|c| format!(
                    "{:.4} ({} below, {} above)",
                    c.at,
                    if c.stable_below { "stable" } else { "unstable" },
                    if c.stable_below { "unstable" } else { "stable" }
                ))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let o = if obs.is_empty() {
        "observed: no change".to_string()
    } else {
        format!(
            "observed: {}",
            obs.iter()
                .map(|c| format!(
                    "{} at {axis} = {}, {} from {axis} = {}",
                    c.from.1.name(),
                    c.from.0,
                    c.to.1.name(),
                    c.to.0
                ))
                .collect::<Vec<_>>()
                .join("; ")
        )
    };
    format!(
        "{p}; {o}{}",
        match verdict {
            Some(true) => " — the observed change brackets the predicted boundary",
            _ => " — the observed changes do not match the predicted boundary (see the runs)",
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use CellClass::*;

    #[test]
    fn no_change_anywhere_agrees_instead_of_claiming_no_bracket() {
        // The case: 10 of 10 runs agree, nothing changes: it used to print
        // "does not bracket" on every line.
        let row: Vec<(f64, CellClass)> = (0..10).map(|i| (i as f64, Converging)).collect();
        let s = statement("be", &[], &[], &row, Some(true));
        assert!(s.contains("no boundary") && s.contains("they agree"), "{s}");
        assert_eq!(matches(&[], &[], &row, Some(true)), Some(true));
        // Negative: predicted unstable throughout, observed converging.
        assert_eq!(matches(&[], &[], &row, Some(false)), Some(false));
        let s = statement("be", &[], &[], &row, Some(false));
        assert!(s.contains("DISAGREE"), "{s}");
    }

    #[test]
    fn a_boundary_in_either_direction_is_bracketed() {
        // Unstable below, stable above (instability falling with the axis).
        let row = [(1.0, Diverging), (2.0, Diverging), (3.0, Converging)];
        let obs = observed(&row);
        assert_eq!(obs.len(), 1);
        let pred = [Crossing {
            at: 2.5,
            stable_below: false,
        }];
        assert_eq!(matches(&pred, &obs, &row, None), Some(true));
        let s = statement("d", &pred, &obs, &row, None);
        assert!(
            s.contains("brackets") && s.contains("diverging at d = 2"),
            "{s}"
        );
        // The wrong direction does not match.
        let wrong = [Crossing {
            at: 2.5,
            stable_below: true,
        }];
        assert_eq!(matches(&wrong, &obs, &row, None), Some(false));
        // A crossing outside the observed change does not match.
        let outside = [Crossing {
            at: 1.5,
            stable_below: false,
        }];
        assert_eq!(matches(&outside, &obs, &row, None), Some(false));
        // A predicted boundary with no observed change does not match.
        let flat = [(1.0, Diverging), (3.0, Diverging)];
        assert_eq!(matches(&pred, &observed(&flat), &flat, None), Some(false));
    }

    #[test]
    fn skipped_values_and_mixed_cells() {
        let row = [
            (1.0, Converging),
            (2.0, NotRun),
            (3.0, Undecided),
            (4.0, Diverging),
        ];
        let obs = observed(&row);
        assert_eq!(obs[0].from.0, 1.0);
        assert_eq!(obs[0].to.0, 4.0);
        let mixed = [(1.0, Converging), (2.0, Mixed)];
        let p = [Crossing {
            at: 1.5,
            stable_below: true,
        }];
        assert_eq!(matches(&p, &observed(&mixed), &mixed, None), Some(false));
        assert_eq!(
            CellClass::fold(["converging", "diverging"].into_iter()),
            Mixed
        );
        assert_eq!(
            CellClass::fold(["converging", "undecided"].into_iter()),
            Converging
        );
        assert_eq!(CellClass::fold(["failed"].into_iter()), Failed);
        assert_eq!(CellClass::fold(std::iter::empty()), NotRun);
    }

    #[test]
    fn predicted_crossings_both_directions() {
        let up = predicted(&|x| Some(x < 2.3), 0.0, 5.0, false);
        assert_eq!(up.len(), 1);
        assert!((up[0].at - 2.3).abs() < 1e-5 && up[0].stable_below);
        let down = predicted(&|x| Some(x > 3.0), 1.0, 6.0, true);
        assert_eq!(
            down,
            vec![Crossing {
                at: 3.5,
                stable_below: false
            }]
        );
        assert!(predicted(&|_| Some(true), 0.0, 1.0, false).is_empty());
    }
}
