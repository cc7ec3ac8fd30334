//! Replay check: drive the model with a recorded schedule and compare every recorded
//! quantity with what the model computes.

use crate::netloop::record::{ServerRow, UserRow};
use crate::netloop::replay::{ReplayError, Schedule};
use crate::netloop::scheme::wave_drift::WaveCorrection;
use crate::netloop::LoopConfig;
use serde::{Deserialize, Serialize};

/// The result of a replay comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayReport {
    /// Ticks compared.
    pub ticks: usize,
    /// Largest absolute difference over every compared value (N or m/s).
    pub max_abs_error: f64,
    /// Largest difference relative to max(|value|, 1e-9).
    pub max_rel_error: f64,
    /// Values that differ at all (not bit-identical).
    pub values_differing: usize,
    /// Values compared.
    pub values_compared: usize,
    /// Where the largest error is: "user1 tick 17 C_x" etc.
    pub worst: String,
    /// True when `max_rel_error ≤ tolerance`.
    pub holds: bool,
    /// Tolerance used (relative).
    pub tolerance: f64,
}

struct Acc {
    max_abs: f64,
    max_rel: f64,
    diff: usize,
    n: usize,
    worst: String,
}

impl Acc {
    fn cmp(&mut self, rec: f64, model: f64, what: impl FnOnce() -> String) {
        self.n += 1;
        // Numeric equality: bit-identical, or +0 against −0 (same value, sign bit only).
        if rec.to_bits() == model.to_bits() || rec == model {
            return;
        }
        self.diff += 1;
        let abs = (rec - model).abs();
        let rel = abs / rec.abs().max(model.abs()).max(1e-9);
        let rel = if rel.is_nan() { f64::INFINITY } else { rel };
        if rel > self.max_rel {
            self.max_rel = rel;
            self.worst = what();
        }
        if abs > self.max_abs || abs.is_nan() {
            self.max_abs = if abs.is_nan() { f64::INFINITY } else { abs };
        }
    }
}

/// Compares recorded rows with the replay of their own schedule.
pub fn check_replay(
    cfg: &LoopConfig,
    user1: &[UserRow],
    user2: &[UserRow],
    server: &[ServerRow],
    tolerance: f64,
) -> Result<ReplayReport, ReplayError> {
    check_replay_with_watchdog(cfg, None, user1, user2, server, tolerance)
}

/// [`check_replay`] of a run whose clients ran the force watchdog with settings `wd`
/// (from the manifest).
pub fn check_replay_with_watchdog(
    cfg: &LoopConfig,
    wd: Option<crate::netloop::watchdog::WatchdogConfig>,
    user1: &[UserRow],
    user2: &[UserRow],
    server: &[ServerRow],
    tolerance: f64,
) -> Result<ReplayReport, ReplayError> {
    check_replay_shaped(cfg, wd, None, user1, user2, server, tolerance)
}

/// [`check_replay_with_watchdog`] of a run whose devices shaped the force
/// (`crate::netloop::replay::replay_shaped`).
pub fn check_replay_shaped(
    cfg: &LoopConfig,
    wd: Option<crate::netloop::watchdog::WatchdogConfig>,
    shaping: Option<crate::device::safety::ShapingLimits>,
    user1: &[UserRow],
    user2: &[UserRow],
    server: &[ServerRow],
    tolerance: f64,
) -> Result<ReplayReport, ReplayError> {
    check_replay_corrected(
        cfg,
        wd,
        shaping,
        WaveCorrection::default(),
        user1,
        user2,
        server,
        tolerance,
    )
}

/// [`check_replay_shaped`] replaying the wave scheme with the drift correction
/// `correction` ([`WaveCorrection::Off`] for a recording made before the correction
/// existed: its user files have no `wave_du` columns).
#[allow(clippy::too_many_arguments)]
pub fn check_replay_corrected(
    cfg: &LoopConfig,
    wd: Option<crate::netloop::watchdog::WatchdogConfig>,
    shaping: Option<crate::device::safety::ShapingLimits>,
    correction: WaveCorrection,
    user1: &[UserRow],
    user2: &[UserRow],
    server: &[ServerRow],
    tolerance: f64,
) -> Result<ReplayReport, ReplayError> {
    // A relayed velocity of a tick past the compared rows (a user ahead of the VE in
    // a truncated real-time recording) is not replayed, and not compared.
    let (sched, ticks) = Schedule::from_recording(user1, user2, server);
    let beyond = |t: Option<u64>| t.is_some_and(|t| t >= ticks as u64);
    let tr = crate::netloop::replay::replay_corrected(cfg, &sched, wd, shaping, correction)?;
    let mut acc = Acc {
        max_abs: 0.0,
        max_rel: 0.0,
        diff: 0,
        n: 0,
        worst: String::new(),
    };
    let axes: Vec<usize> = (0..3).filter(|&a| cfg.axes[a]).collect();
    let sfx = ["x", "y", "z"];
    for (name, rec, model) in [("user1", user1, &tr.user1), ("user2", user2, &tr.user2)] {
        for n in 0..ticks {
            let (r, m) = (&rec[n], &model[n]);
            for &a in &axes {
                for (col, rv, mv) in [
                    ("R", r.r[a], m.r[a]),
                    ("X", r.x[a], m.x[a]),
                    ("O", r.o[a], m.o[a]),
                    ("Y", r.y[a], m.y[a]),
                    ("C", r.c[a], m.c[a]),
                    ("F", r.f[a], m.f[a]),
                ] {
                    acc.cmp(rv, mv, || format!("{name} tick {n} {col}_{}", sfx[a]));
                }
            }
            acc.cmp(r.po_energy_j, m.po_energy_j, || {
                format!("{name} tick {n} po_energy_j")
            });
            if matches!(cfg.scheme, crate::netloop::scheme::Scheme::Tdpa { .. }) {
                acc.cmp(r.alpha_ns_per_m, m.alpha_ns_per_m, || {
                    format!("{name} tick {n} alpha_ns_per_m")
                });
                acc.cmp(r.tdpa_w_j, m.tdpa_w_j, || {
                    format!("{name} tick {n} tdpa_w_j")
                });
            }
            if matches!(cfg.scheme, crate::netloop::scheme::Scheme::Wave { .. }) {
                for &a in &axes {
                    acc.cmp(r.wave_du[a], m.wave_du[a], || {
                        format!("{name} tick {n} wave_du_{}", sfx[a])
                    });
                    acc.cmp(r.wave_dv[a], m.wave_dv[a], || {
                        format!("{name} tick {n} wave_dv_{}", sfx[a])
                    });
                }
            }
        }
    }
    for n in 0..ticks {
        let (r, m) = (&server[n], &tr.server[n]);
        for &a in &axes {
            for (col, rv, mv) in [
                ("Y1", r.y1[a], m.y1[a]),
                ("Y2", r.y2[a], m.y2[a]),
                ("V", r.v[a], m.v[a]),
                ("C1", r.c1[a], m.c1[a]),
            ] {
                acc.cmp(rv, mv, || format!("server tick {n} {col}_{}", sfx[a]));
            }
            // The relayed velocities: the recorded tick's X of that user's replay.
            for (col, rv, mv, t) in [
                ("X1", r.x1[a], m.x1[a], r.x1_tick),
                ("X2", r.x2[a], m.x2[a], r.x2_tick),
            ] {
                if !beyond(t) {
                    acc.cmp(rv, mv, || format!("server tick {n} {col}_{}", sfx[a]));
                }
            }
        }
    }
    Ok(ReplayReport {
        ticks,
        max_abs_error: acc.max_abs,
        max_rel_error: acc.max_rel,
        values_differing: acc.diff,
        values_compared: acc.n,
        worst: acc.worst,
        holds: acc.max_rel <= tolerance,
        tolerance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::netloop::offline::simulate;
    use crate::plant::{Axis, PlantSpec};

    fn cfg() -> LoopConfig {
        LoopConfig::symmetric(
            PlantSpec::Thesis(Axis::X),
            0.01,
            1,
            1.0,
            14.8,
            30.0,
            0.0,
            1.0,
        )
    }

    #[test]
    fn an_exact_recording_holds() {
        let c = cfg();
        let t = simulate(&c, 400).unwrap();
        let r = check_replay(&c, &t.user1, &t.user2, &t.server, 1e-12).unwrap();
        assert!(r.holds, "{r:?}");
        assert_eq!((r.ticks, r.values_differing), (400, 0));
        assert_eq!(r.values_compared, 400 * (2 * 7 + 6));
    }

    /// One value changed by 1e-6 relative fails the replay and is named.
    #[test]
    fn one_value_changed_by_1e_6_fails_and_is_named() {
        let c = cfg();
        let mut t = simulate(&c, 400).unwrap();
        t.user2[123].c[0] *= 1.0 + 1e-6;
        let r = check_replay(&c, &t.user1, &t.user2, &t.server, 1e-12).unwrap();
        assert!(!r.holds);
        // The changed value is an input of the recorded rows only: nothing else moves.
        assert_eq!(r.values_differing, 1);
        assert_eq!(r.worst, "user2 tick 123 C_x");
        assert!((r.max_rel_error - 1e-6).abs() < 1e-9, "{r:?}");
        // A loose enough tolerance accepts it: the tolerance is what decides.
        assert!(
            check_replay(&c, &t.user1, &t.user2, &t.server, 1e-5)
                .unwrap()
                .holds
        );
    }

    #[test]
    fn server_and_energy_columns_are_compared_and_nan_fails() {
        let c = cfg();
        let t = simulate(&c, 100).unwrap();
        let mut s = t.server.clone();
        s[50].v[0] = f64::NAN;
        let r = check_replay(&c, &t.user1, &t.user2, &s, 1e-12).unwrap();
        assert!(!r.holds);
        assert_eq!(r.worst, "server tick 50 V_x");
        let mut u = t.user1.clone();
        u[70].po_energy_j += 1.0;
        let r = check_replay(&c, &u, &t.user2, &t.server, 1e-12).unwrap();
        assert_eq!(r.worst, "user1 tick 70 po_energy_j");
    }

    /// The server's relayed velocities are checked against the users' replayed X:
    /// a changed value fails and is named, and so does a relayed tick that names
    /// another sample than the one recorded; a recording from before the columns
    /// (no ticks, zeros) holds.
    #[test]
    fn the_relayed_velocities_are_compared() {
        let c = cfg();
        let t = simulate(&c, 100).unwrap();
        assert!(t.server[60].x2[0] != 0.0);
        let mut s = t.server.clone();
        s[60].x2[0] *= 1.0 + 1e-9;
        let r = check_replay(&c, &t.user1, &t.user2, &s, 1e-12).unwrap();
        assert!(!r.holds);
        assert_eq!(
            (r.values_differing, r.worst.as_str()),
            (1, "server tick 60 X2_x")
        );
        let mut s = t.server.clone();
        s[40].x1_tick = Some(20);
        let r = check_replay(&c, &t.user1, &t.user2, &s, 1e-12).unwrap();
        assert_eq!(r.worst, "server tick 40 X1_x");
        let old: Vec<ServerRow> = t
            .server
            .iter()
            .map(|r| ServerRow {
                x1: [0.0; 3],
                x2: [0.0; 3],
                x1_tick: None,
                x2_tick: None,
                ..*r
            })
            .collect();
        let r = check_replay(&c, &t.user1, &t.user2, &old, 1e-12).unwrap();
        assert!(r.holds && r.values_differing == 0, "{r:?}");
    }

    #[test]
    fn signed_zero_is_equal() {
        let mut a = Acc {
            max_abs: 0.0,
            max_rel: 0.0,
            diff: 0,
            n: 0,
            worst: String::new(),
        };
        a.cmp(0.0, -0.0, || "z".into());
        a.cmp(1.0, 1.0 + f64::EPSILON, || "e".into());
        assert_eq!((a.n, a.diff), (2, 1));
        assert_eq!(a.worst, "e");
    }

    /// An inactive axis is not compared: a y value on an x-only config is no
    /// difference; on an xyz config it is.
    #[test]
    fn every_active_axis_is_compared() {
        let mut c = cfg();
        let t = simulate(&c, 60).unwrap();
        let mut u = t.user1.clone();
        u[30].y[1] = 5.0;
        assert!(
            check_replay(&c, &u, &t.user2, &t.server, 1e-12)
                .unwrap()
                .holds
        );
        c.axes = [true, true, true];
        let t = simulate(&c, 60).unwrap();
        let mut u = t.user1.clone();
        u[30].y[2] += 1e-3;
        let r = check_replay(&c, &u, &t.user2, &t.server, 1e-12).unwrap();
        assert_eq!(r.worst, "user1 tick 30 Y_z");
    }
}
