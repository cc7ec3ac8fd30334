//! Replays the loop under an arbitrary (recorded) schedule: which remote tick's
//! velocity each user used, which server tick's force each user applied, and which
//! client ticks' coupling forces the server used. With the nominal schedule this is
//! exactly [`super::offline::simulate`]; with a recorded real-time schedule it is the
//! model the recording must equal.

use super::config::{ConfigError, LoopConfig};
use super::offline::Trajectory;
use super::record::{
    ServerRow, UserRow, FLAG_COUPLING_HELD, FLAG_RESYNC, FLAG_SKIPPED, FLAG_STALE, FLAG_WAVE_ZERO,
    FLAG_Y1_STALE, FLAG_Y2_STALE,
};
use super::relay::set_relayed;
use super::scheme::tdpa::{tdpa_commit, tdpa_control, TdpaCommand, TdpaPort};
use super::scheme::wave::{wave_return, wave_send};
use super::scheme::wave_drift::{WaveCorrection, WaveEnd, WaveIntegrals, WaveSample};
use super::scheme::Scheme;
use super::server_step::{ve_hold, ve_step, VeState};
use super::user::UserSide;
use super::watchdog::{ForceWatchdog, WatchdogConfig};

/// What one user used at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct UserTickSchedule {
    /// Remote tick of the `X_j` used (None: none yet, zeros).
    pub xj_tick: Option<u64>,
    /// Server tick of the `C_i` applied (None: none yet, zeros).
    pub c_tick: Option<u64>,
    /// The recorded flags that drive the replay: [`FLAG_SKIPPED`] (the client did not
    /// run the tick: the device held the last applied force, the coupling held),
    /// [`FLAG_RESYNC`] (the watchdog slews from the held force), [`FLAG_STALE`]
    /// (the watchdog's wall-clock trip decision) and [`FLAG_COUPLING_HELD`] (the
    /// coupling held after a stale tick). 0 in the nominal schedule.
    pub flags: u32,
}

/// What the server used at one VE tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ServerTickSchedule {
    /// Client tick of `Y_1` used.
    pub y1_tick: Option<u64>,
    /// Client tick of `Y_2` used.
    pub y2_tick: Option<u64>,
    /// The recorded hold/fade decisions: [`FLAG_Y1_STALE`], [`FLAG_Y2_STALE`]; with
    /// either, the VE is held ([`ve_hold`]).
    pub flags: u32,
    /// Client tick of the `X_1` the server relayed to user 2 (None: nothing relayed).
    pub x1_tick: Option<u64>,
    /// Client tick of the `X_2` the server relayed to user 1.
    pub x2_tick: Option<u64>,
}

/// A complete schedule for `n` ticks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Schedule {
    /// Per user, per tick.
    pub users: [Vec<UserTickSchedule>; 2],
    /// Per VE tick.
    pub server: Vec<ServerTickSchedule>,
}

impl Schedule {
    /// The nominal schedule of `cfg` for `ticks` ticks (delay d, same-tick force).
    pub fn nominal(cfg: &LoopConfig, ticks: u64) -> Schedule {
        let mut s = Schedule::default();
        for n in 0..ticks {
            for i in 0..2 {
                s.users[i].push(UserTickSchedule {
                    xj_tick: n.checked_sub(cfg.delays[i] as u64),
                    c_tick: Some(n),
                    flags: 0,
                });
            }
            // The relay of VE tick n is what the partner uses at its tick n + 1.
            let relayed = |j: usize| (n + 1).checked_sub(cfg.delays[j] as u64).map(|t| t.min(n));
            s.server.push(ServerTickSchedule {
                y1_tick: Some(n),
                y2_tick: Some(n),
                flags: 0,
                x1_tick: relayed(1),
                x2_tick: relayed(0),
            });
        }
        s
    }

    /// The schedule of a recording's common ticks (the rows all three files hold):
    /// [`Schedule::from_rows`] on them, with a relayed velocity of a tick past them
    /// (a user ahead of the VE in a truncated real-time recording) dropped, since it
    /// cannot be replayed. Returns the schedule and the number of ticks.
    pub fn from_recording(
        user1: &[UserRow],
        user2: &[UserRow],
        server: &[ServerRow],
    ) -> (Schedule, usize) {
        let ticks = user1.len().min(user2.len()).min(server.len());
        let mut sched = Schedule::from_rows(&user1[..ticks], &user2[..ticks], &server[..ticks]);
        for s in &mut sched.server {
            for t in [&mut s.x1_tick, &mut s.x2_tick] {
                if t.is_some_and(|t| t >= ticks as u64) {
                    *t = None;
                }
            }
        }
        (sched, ticks)
    }

    /// Extracts the schedule from recorded rows.
    pub fn from_rows(user1: &[UserRow], user2: &[UserRow], server: &[ServerRow]) -> Schedule {
        let u = |rows: &[UserRow]| {
            rows.iter()
                .map(|r| UserTickSchedule {
                    xj_tick: r.xj_tick,
                    c_tick: r.c_tick,
                    flags: r.flags & (FLAG_SKIPPED | FLAG_RESYNC | FLAG_STALE | FLAG_COUPLING_HELD),
                })
                .collect()
        };
        Schedule {
            users: [u(user1), u(user2)],
            server: server
                .iter()
                .map(|r| ServerTickSchedule {
                    y1_tick: r.y1_tick,
                    y2_tick: r.y2_tick,
                    flags: r.flags & (FLAG_Y1_STALE | FLAG_Y2_STALE),
                    x1_tick: r.x1_tick,
                    x2_tick: r.x2_tick,
                })
                .collect(),
        }
    }
}

/// Why a schedule cannot be replayed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A schedule entry refers to a tick that had not happened yet.
    #[error("non-causal schedule at {who} tick {tick}: uses tick {used}")]
    NonCausal {
        /// Which party.
        who: &'static str,
        /// The tick being replayed.
        tick: u64,
        /// The tick it refers to.
        used: u64,
    },
    /// The user and server schedules have different lengths.
    #[error("schedule lengths differ: user1 {0}, user2 {1}, server {2}")]
    Length(usize, usize, usize),
}

fn fetch(
    hist: &[[f64; 3]],
    t: Option<u64>,
    who: &'static str,
    n: u64,
) -> Result<[f64; 3], ReplayError> {
    match t {
        None => Ok([0.0; 3]),
        Some(m) => hist.get(m as usize).copied().ok_or(ReplayError::NonCausal {
            who,
            tick: n,
            used: m,
        }),
    }
}

/// Replays `cfg` under `sched`. The ticks run are the length of the user schedules.
pub fn replay(cfg: &LoopConfig, sched: &Schedule) -> Result<Trajectory, ReplayError> {
    replay_with_watchdog(cfg, sched, None)
}

/// [`replay`] of a run whose clients limited the force with a [`ForceWatchdog`] of
/// settings `wd`: the same state machine runs on the recorded schedule, fed the
/// recorded decisions (`FLAG_STALE`, `FLAG_RESYNC`), so a run in which it acted still
/// replays exactly. Skipped ticks (`FLAG_SKIPPED`) hold the last applied force on the
/// device and the coupling's previous output. The server's hold/fade of a silent
/// user's `Y` (`FLAG_Y1_STALE`, `FLAG_Y2_STALE`) runs the same state machine at the
/// default ramp and step bound, and the VE is held on those ticks; without those flags
/// it passes `Y` through bit for bit. A held coupling (`FLAG_COUPLING_HELD`) keeps its
/// previous output, as on a skipped tick.
pub fn replay_with_watchdog(
    cfg: &LoopConfig,
    sched: &Schedule,
    wd: Option<WatchdogConfig>,
) -> Result<Trajectory, ReplayError> {
    replay_shaped(cfg, sched, wd, None)
}

/// [`replay_with_watchdog`] of a run whose devices shaped the force beyond the loop's
/// defaults (`shaping`: the wrapper's impulse limit and ramp on enable, from the
/// run's manifest); None or no limit set is [`replay_with_watchdog`] bit for bit.
pub fn replay_shaped(
    cfg: &LoopConfig,
    sched: &Schedule,
    wd: Option<WatchdogConfig>,
    shaping: Option<crate::device::safety::ShapingLimits>,
) -> Result<Trajectory, ReplayError> {
    replay_corrected(cfg, sched, wd, shaping, WaveCorrection::default())
}

/// [`replay_shaped`] with the wave scheme's drift correction `correction` (the
/// default, [`WaveCorrection::Capped`], is what the offline loop and the client
/// run): [`WaveCorrection::Off`] replays a recording made before the correction
/// existed, or asks what a run would have been without it.
pub fn replay_corrected(
    cfg: &LoopConfig,
    sched: &Schedule,
    wd: Option<WatchdogConfig>,
    shaping: Option<crate::device::safety::ShapingLimits>,
    correction: WaveCorrection,
) -> Result<Trajectory, ReplayError> {
    cfg.validate()?;
    let wave_b = match cfg.scheme {
        Scheme::Wave { b_ns_per_m } => Some(b_ns_per_m),
        _ => None,
    };
    // Wave: the waves `u`, `v` and their integrals each user sent with its velocity
    // of each tick; the partner's arrive with the sample of `xj_tick`.
    let mut hw: [Vec<WaveSample>; 2] = [Vec::new(), Vec::new()];
    let mut ints = [WaveIntegrals::default(); 2];
    let mut reflected = [[0.0; 3]; 2];
    // Each user's end for the partner's waves (each sample at most once, the drift
    // correction), whether this tick's were zeroed (FLAG_WAVE_ZERO) and the
    // corrections applied.
    let mut ends = [WaveEnd::new(correction); 2];
    let mut zeroed = [0u32; 2];
    let mut drift = [([0.0; 3], [0.0; 3]); 2];
    let alpha_max = cfg.scheme.tdpa_params();
    let mut ports = [TdpaPort::default(); 2];
    // `E_in` each user sent with its velocity of each tick (TDPA), J.
    let mut he: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let mut wds = wd.map(|w| [0, 1].map(|_| ForceWatchdog::new(w)));
    let mut fades = [0, 1].map(|_| ForceWatchdog::new(WatchdogConfig::default_for(cfg.period_s)));
    let mut held_force = [[0.0; 3]; 2];
    let ticks = sched.users[0].len();
    if sched.users[1].len() != ticks || sched.server.len() != ticks {
        return Err(ReplayError::Length(
            sched.users[0].len(),
            sched.users[1].len(),
            sched.server.len(),
        ));
    }
    let t = cfg.period_s;
    let mut users = match shaping.filter(|s| !s.is_none()) {
        None => [UserSide::new(cfg, 0)?, UserSide::new(cfg, 1)?],
        Some(s) => {
            let l =
                crate::device::safety::SafetyLimits::for_loop(t, cfg.force_limit_n).with_shaping(s);
            [
                UserSide::with_limits(cfg, 0, l)?,
                UserSide::with_limits(cfg, 1, l)?,
            ]
        }
    };
    let mut ve = VeState::default();
    let mut hx: [Vec<[f64; 3]>; 2] = [Vec::with_capacity(ticks), Vec::with_capacity(ticks)];
    let mut hy: [Vec<[f64; 3]>; 2] = [Vec::with_capacity(ticks), Vec::with_capacity(ticks)];
    let mut hc1: Vec<[f64; 3]> = Vec::with_capacity(ticks);
    let mut tr = Trajectory::default();
    for idx in 0..ticks {
        let n = idx as u64;
        let x = [users[0].velocity(), users[1].velocity()];
        hx[0].push(x[0]);
        hx[1].push(x[1]);
        if alpha_max.is_some() {
            he[0].push(ports[0].e_in_j);
            he[1].push(ports[1].e_in_j);
        }
        let mut o = [[0.0; 3]; 2];
        let mut y = [[0.0; 3]; 2];
        // Wave: a user whose sample is the partner's sample of this very tick (a real-time
        // run whose partner ran tick n first) needs the partner's waves of tick n, so the
        // partner runs first. (The raw relay needs only the velocities, all sampled
        // above.) Both users on each other's tick n is a cycle, refused by `fetch`.
        let order = if wave_b.is_some() && sched.users[0][idx].xj_tick == Some(n) {
            [1, 0]
        } else {
            [0, 1]
        };
        for i in order {
            let j = 1 - i;
            if let Some(b) = wave_b {
                // The partner's waves of the sample used (pushed below for every
                // tick, so the fetch is by tick like the velocity's).
                let src = sched.users[i][idx].xj_tick;
                let sample = match src {
                    None => WaveSample::default(),
                    Some(m) => *hw[j].get(m as usize).ok_or(ReplayError::NonCausal {
                        who: "user",
                        tick: n,
                        used: m,
                    })?,
                };
                // A skipped tick took nothing and sent nothing (the client did not
                // run it): its waves are computed but never used, and its integrals
                // do not grow.
                let skipped = sched.users[i][idx].flags & FLAG_SKIPPED != 0;
                let (u_arr, v_arr) = if skipped {
                    drift[i] = ([0.0; 3], [0.0; 3]);
                    zeroed[i] = 0;
                    (sample.u, sample.v)
                } else {
                    let a = ends[i].take(t, src, &sample);
                    drift[i] = (a.du, a.dv);
                    zeroed[i] = if a.zeroed { FLAG_WAVE_ZERO } else { 0 };
                    (a.u, a.v)
                };
                let (u_i, f_i) = wave_send(b, x[i], v_arr);
                reflected[i] = f_i;
                let v_i = if sched.users[i][idx].flags & (FLAG_SKIPPED | FLAG_COUPLING_HELD) != 0 {
                    (o[i], y[i]) = users[i].hold_coupling();
                    wave_return(b, u_arr, y[i])
                } else {
                    let r = users[i].couple_wave(cfg, b, x[i], u_arr);
                    (o[i], y[i]) = (r.o, r.y);
                    r.v
                };
                hw[i].push(if skipped {
                    WaveSample {
                        u: u_i,
                        v: v_i,
                        u_int: ints[i].u,
                        v_int: ints[i].v,
                    }
                } else {
                    ints[i].send(t, u_i, v_i)
                });
                hy[i].push(y[i]);
                continue;
            }
            if sched.users[i][idx].flags & (FLAG_SKIPPED | FLAG_COUPLING_HELD) != 0 {
                (o[i], y[i]) = users[i].hold_coupling();
                hy[i].push(y[i]);
                continue;
            }
            let xj = fetch(&hx[j], sched.users[i][idx].xj_tick, "user", n)?;
            let (oi, yi) = users[i].couple(cfg, x[i], xj);
            o[i] = oi;
            y[i] = yi;
            hy[i].push(yi);
        }
        let ss = sched.server[idx];
        let y1 = fetch(&hy[0], ss.y1_tick, "server", n)?;
        let y2 = fetch(&hy[1], ss.y2_tick, "server", n)?;
        let y1 = fades[0]
            .apply_stale(ss.flags & FLAG_Y1_STALE != 0, y1)
            .force;
        let y2 = fades[1]
            .apply_stale(ss.flags & FLAG_Y2_STALE != 0, y2)
            .force;
        let (c1, _c2, v) = if ss.flags & (FLAG_Y1_STALE | FLAG_Y2_STALE) != 0 {
            ve_hold(&ve, &cfg.ve)
        } else {
            ve_step(&mut ve, &cfg.ve, t, y1, y2)
        };
        hc1.push(c1);
        tr.server.push(ServerRow {
            tick: n,
            t_s: n as f64 * t,
            y1,
            y2,
            v,
            c1,
            y1_tick: ss.y1_tick,
            y2_tick: ss.y2_tick,
            flags: ss.flags,
            ..ServerRow::default()
        });
        for i in 0..2 {
            let us = sched.users[i][idx];
            let mut c = fetch(&hc1, us.c_tick, "user", n)?;
            if i == 1 {
                for v in c.iter_mut() {
                    *v = -*v;
                }
            }
            // The scheme's whole command (TDPA's damper on C, or C plus the wave
            // sender-end force), then the watchdog on that total, then TDPA books
            // the force let through: the client's order (`docs/schemes.md`).
            let (force, alpha, observer_j) = if us.flags & FLAG_SKIPPED != 0 {
                (held_force[i], 0.0, 0.0)
            } else {
                // TDPA: the observer takes the E_in that came with the remote
                // velocity used (xj_tick), the controller adds α·X.
                let e = match (alpha_max, us.xj_tick) {
                    (None, _) | (_, None) => 0.0,
                    (Some(_), Some(m)) => {
                        *he[1 - i].get(m as usize).ok_or(ReplayError::NonCausal {
                            who: "user",
                            tick: n,
                            used: m,
                        })?
                    }
                };
                let pc = match alpha_max {
                    Some((am, step)) => tdpa_control(&ports[i], t, am, step, e, c, x[i]),
                    None => TdpaCommand {
                        force_n: c,
                        ..TdpaCommand::default()
                    },
                };
                let (cmd, alpha) = (pc.force_n, pc.alpha_ns_per_m);
                let cmd = match wave_b {
                    Some(_) => {
                        let f = reflected[i];
                        [cmd[0] + f[0], cmd[1] + f[1], cmd[2] + f[2]]
                    }
                    None => cmd,
                };
                let force = match wds.as_mut() {
                    Some(w) => {
                        // After skipped ticks: the client's own stall (resync);
                        // otherwise a skipped VE tick or a burst (rebase).
                        let after_skip =
                            idx > 0 && sched.users[i][idx - 1].flags & FLAG_SKIPPED != 0;
                        if us.flags & FLAG_RESYNC != 0 {
                            if after_skip {
                                w[i].resync();
                            } else {
                                w[i].rebase();
                            }
                        }
                        w[i].apply_stale(us.flags & FLAG_STALE != 0, cmd).force
                    }
                    None => cmd,
                };
                let observer_j = match alpha_max {
                    Some(_) => tdpa_commit(&mut ports[i], t, e, force, pc.alpha_ns_per_m, x[i]),
                    None => 0.0,
                };
                (force, alpha, observer_j)
            };
            held_force[i] = force;
            let act = users[i].actuate(cfg, n, force);
            let row = UserRow {
                tick: n,
                t_s: n as f64 * t,
                r: act.r,
                x: x[i],
                o: o[i],
                y: y[i],
                c,
                xj_tick: us.xj_tick,
                c_tick: us.c_tick,
                late_us: 0.0,
                flags: act.flags | us.flags | zeroed[i],
                po_energy_j: act.po_energy_j,
                f: act.force_n,
                alpha_ns_per_m: alpha,
                tdpa_w_j: observer_j,
                wave_du: drift[i].0,
                wave_dv: drift[i].1,
            };
            if i == 0 {
                tr.user1.push(row);
            } else {
                tr.user2.push(row);
            }
        }
    }
    // The relayed velocities: the replayed X of the recorded ticks (in real time a
    // user ahead of the VE can have its tick m + 1 relayed at VE tick m, so this runs
    // once every user row exists).
    let Trajectory {
        user1,
        user2,
        server,
    } = &mut tr;
    for (row, ss) in server.iter_mut().zip(&sched.server) {
        if let Some(used) = set_relayed(row, ss.x1_tick, ss.x2_tick, user1, user2) {
            return Err(ReplayError::NonCausal {
                who: "server relay",
                tick: row.tick,
                used,
            });
        }
    }
    Ok(tr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::netloop::offline::simulate;
    use crate::plant::{Axis, PlantSpec};

    fn cfg() -> LoopConfig {
        LoopConfig::symmetric(
            PlantSpec::Thesis(Axis::X),
            0.001,
            1,
            1050.0,
            30.0,
            10.0,
            0.0,
            1.0,
        )
    }

    /// User 1 skipped ticks 5..150 (a client stall in the start transient) and
    /// resynchronised at 150.
    fn stalled() -> Schedule {
        let mut s = Schedule::nominal(&cfg(), 400);
        for n in 5..150 {
            let u = &mut s.users[0][n];
            u.flags = FLAG_SKIPPED;
            (u.c_tick, u.xj_tick) = (Some(4), Some(3));
            s.server[n].y1_tick = Some(4);
            s.users[1][n + 1].xj_tick = Some(4);
        }
        s.users[0][150].flags = FLAG_RESYNC;
        s
    }

    #[test]
    fn skipped_ticks_hold_the_force_and_the_coupling_and_resync_returns_bumplessly() {
        let wd = WatchdogConfig::default_for(0.001);
        let tr = replay_with_watchdog(&cfg(), &stalled(), Some(wd)).unwrap();
        let u = &tr.user1;
        for n in 5..150 {
            // Ks·(R − C) with C held: the device kept the last applied force.
            assert_eq!(u[n].f, u[4].f, "tick {n}");
            assert_eq!(u[n].y, u[4].y);
        }
        // The first tick run again moves the force by at most 0.1 N beyond the
        // commanded force's own change...
        assert!((u[150].f[0] - u[149].f[0]).abs() <= 0.1 + 1e-12);
        // ... although the commanded force itself jumped (the VE ran on).
        let jump = (u[150].c[0] - u[149].c[0]).abs();
        assert!(jump > 0.1, "{jump}");
        // The flags decide: without them the same ticks are ordinary and differ.
        let mut plain = stalled();
        for n in 5..=150 {
            plain.users[0][n].flags = 0;
        }
        let tp = replay_with_watchdog(&cfg(), &plain, Some(wd)).unwrap();
        assert_ne!(tp.user1[120].y, u[120].y);
        assert_ne!(tp.user1[150].f, u[150].f);
    }

    #[test]
    fn the_servers_stale_flags_fade_y_and_nothing_else_does() {
        let mut s = Schedule::nominal(&cfg(), 300);
        for n in 50..300 {
            s.server[n].flags = FLAG_Y2_STALE;
        }
        let tr = replay(&cfg(), &s).unwrap();
        let off = replay(&cfg(), &Schedule::nominal(&cfg(), 300)).unwrap();
        assert_eq!(tr.server[49], off.server[49]);
        for w in tr.server[50..].windows(2) {
            assert!((w[1].y2[0] - w[0].y2[0]).abs() <= 0.1 + 1e-12);
        }
        assert_eq!(tr.server[299].y2, [0.0; 3]);
        assert_ne!(off.server[299].y2, [0.0; 3]);
        // The VE is held on the flagged ticks: V stops where it was at tick 49 and
        // C_1 is the spring's k·V; the nominal run's V moves on.
        for r in &tr.server[50..] {
            assert_eq!(r.v, tr.server[49].v);
            assert_eq!(r.c1[0], cfg().ve.k * r.v[0]);
        }
        assert_ne!(off.server[299].v, off.server[49].v);
    }

    #[test]
    fn a_held_coupling_keeps_its_output_and_resumes_from_it() {
        let mut s = Schedule::nominal(&cfg(), 300);
        for n in 100..200 {
            s.users[0][n].flags = FLAG_COUPLING_HELD;
        }
        let tr = replay(&cfg(), &s).unwrap();
        let off = replay(&cfg(), &Schedule::nominal(&cfg(), 300)).unwrap();
        assert_eq!(tr.user1[99], off.user1[99]);
        for r in &tr.user1[100..200] {
            assert_eq!((r.o, r.y), (tr.user1[99].o, tr.user1[99].y));
        }
        // Without the flag the coupling moves: the decision is the flag's.
        assert_ne!(off.user1[150].y, off.user1[99].y);
        // After the hold the coupling steps again, from the held state.
        assert_ne!(tr.user1[200].y, tr.user1[199].y);
    }

    /// The thesis-analysis loop (T = 0.01 s, k = 30, Ke = 1, be = 14.8, d = 1).
    fn thesis_cfg() -> LoopConfig {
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

    /// The nominal schedule replays the offline simulation bit for bit.
    #[test]
    fn nominal_schedule_is_the_offline_simulation() {
        let c = thesis_cfg();
        let a = simulate(&c, 500).unwrap();
        let b = replay(&c, &Schedule::nominal(&c, 500)).unwrap();
        assert_eq!(a.user1, b.user1);
        assert_eq!(a.user2, b.user2);
        assert_eq!(a.server, b.server);
    }

    /// A schedule that used 2-tick-old velocities gives another trajectory: the
    /// replay follows the schedule, not the config's d.
    #[test]
    fn the_schedule_decides_not_the_config() {
        let c = thesis_cfg();
        let mut s = Schedule::nominal(&c, 300);
        for u in &mut s.users {
            for (n, e) in u.iter_mut().enumerate() {
                e.xj_tick = (n as u64).checked_sub(2);
            }
        }
        let nominal = replay(&c, &Schedule::nominal(&c, 300)).unwrap();
        let late = replay(&c, &s).unwrap();
        assert_ne!(nominal.user1[299].c, late.user1[299].c);
        let mut c2 = c.clone();
        c2.delays = [2, 2];
        assert_eq!(late.user1, simulate(&c2, 300).unwrap().user1);
    }

    /// A real-time wave run whose partner ran tick n first: user 1 takes user 2's
    /// sample of its own tick (effective delay 0 one way). The replay runs user 2 first
    /// on those ticks and gives the mirror image of the same schedule with the users
    /// swapped (antisymmetric inputs, identical plants), which runs in the natural
    /// order; both on each other's tick n is a cycle and refused.
    #[test]
    fn a_wave_sample_of_the_same_tick_replays_in_dependency_order() {
        let mut c = cfg();
        c.scheme = Scheme::Wave { b_ns_per_m: 33.0 };
        let mut s = Schedule::nominal(&c, 300);
        for n in 50..60 {
            s.users[0][n].xj_tick = Some(n as u64);
        }
        let a = replay(&c, &s).expect("user 2 runs first on those ticks");
        let mut m = s.clone();
        m.users.swap(0, 1);
        let b = replay(&c, &m).unwrap();
        for (r, q) in a.user1.iter().zip(&b.user2) {
            assert_eq!(r.x[0], -q.x[0], "tick {}", r.tick);
            assert_eq!(r.y[0], -q.y[0], "tick {}", r.tick);
        }
        // The same-tick sample changed the run (the schedule decides).
        let nominal = replay(&c, &Schedule::nominal(&c, 300)).unwrap();
        assert_ne!(nominal.user1[60].y, a.user1[60].y);
        s.users[1][55].xj_tick = Some(55);
        assert!(matches!(
            replay(&c, &s),
            Err(ReplayError::NonCausal { tick: 55, .. })
        ));
    }

    #[test]
    fn non_causal_and_ragged_schedules_are_errors() {
        let c = thesis_cfg();
        let mut s = Schedule::nominal(&c, 50);
        s.users[1][10].c_tick = Some(11);
        assert_eq!(
            replay(&c, &s).unwrap_err(),
            ReplayError::NonCausal {
                who: "user",
                tick: 10,
                used: 11
            }
        );
        let mut s = Schedule::nominal(&c, 50);
        s.server[20].y1_tick = Some(21);
        assert!(matches!(
            replay(&c, &s),
            Err(ReplayError::NonCausal { who: "server", .. })
        ));
        let mut s = Schedule::nominal(&c, 50);
        s.server[49].x2_tick = Some(50);
        assert_eq!(
            replay(&c, &s).unwrap_err(),
            ReplayError::NonCausal {
                who: "server relay",
                tick: 49,
                used: 50
            }
        );
        let mut s = Schedule::nominal(&c, 50);
        s.server.pop();
        assert_eq!(replay(&c, &s).unwrap_err(), ReplayError::Length(50, 50, 49));
    }

    /// Rows round-trip to the same schedule.
    #[test]
    fn from_rows_reads_the_recorded_ticks() {
        let c = thesis_cfg();
        let s = Schedule::nominal(&c, 40);
        let t = replay(&c, &s).unwrap();
        assert_eq!(Schedule::from_rows(&t.user1, &t.user2, &t.server), s);
    }
}
