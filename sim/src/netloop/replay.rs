//! Replays the loop under an arbitrary (recorded) schedule: which remote tick's
//! velocity each user used, which server tick's force each user applied, and which
//! client ticks' coupling forces the server used. With the nominal schedule this is
//! exactly [`super::offline::simulate`]; with a recorded real-time schedule it is the
//! model the recording must equal.

use super::config::{ConfigError, LoopConfig};
use super::offline::Trajectory;
use super::record::{ServerRow, UserRow};
use super::server_step::{ve_step, VeState};
use super::user::UserSide;

/// What one user used at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct UserTickSchedule {
    /// Remote tick of the `X_j` used (None: none yet, zeros).
    pub xj_tick: Option<u64>,
    /// Server tick of the `C_i` applied (None: none yet, zeros).
    pub c_tick: Option<u64>,
}

/// What the server used at one VE tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ServerTickSchedule {
    /// Client tick of `Y_1` used.
    pub y1_tick: Option<u64>,
    /// Client tick of `Y_2` used.
    pub y2_tick: Option<u64>,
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
                });
            }
            s.server.push(ServerTickSchedule {
                y1_tick: Some(n),
                y2_tick: Some(n),
            });
        }
        s
    }

    /// Extracts the schedule from recorded rows.
    pub fn from_rows(user1: &[UserRow], user2: &[UserRow], server: &[ServerRow]) -> Schedule {
        let u = |rows: &[UserRow]| {
            rows.iter()
                .map(|r| UserTickSchedule {
                    xj_tick: r.xj_tick,
                    c_tick: r.c_tick,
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

/// [`replay`] of a run whose clients limited the force with a
/// [`ForceWatchdog`](super::watchdog::ForceWatchdog) of settings `wd`: the same state
/// machine runs on the recorded schedule (fresh = the recorded `c_tick` moved
/// forward), so a run in which it acted still replays exactly.
pub fn replay_with_watchdog(
    cfg: &LoopConfig,
    sched: &Schedule,
    wd: Option<super::watchdog::WatchdogConfig>,
) -> Result<Trajectory, ReplayError> {
    cfg.validate()?;
    let mut wds = wd.map(|w| [0, 1].map(|_| super::watchdog::ForceWatchdog::new(w)));
    let ticks = sched.users[0].len();
    if sched.users[1].len() != ticks || sched.server.len() != ticks {
        return Err(ReplayError::Length(
            sched.users[0].len(),
            sched.users[1].len(),
            sched.server.len(),
        ));
    }
    let t = cfg.period_s;
    let mut users = [UserSide::new(cfg, 0)?, UserSide::new(cfg, 1)?];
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
        let mut o = [[0.0; 3]; 2];
        let mut y = [[0.0; 3]; 2];
        for i in 0..2 {
            let j = 1 - i;
            let xj = fetch(&hx[j], sched.users[i][idx].xj_tick, "user", n)?;
            let (oi, yi) = users[i].couple(cfg, x[i], xj);
            o[i] = oi;
            y[i] = yi;
            hy[i].push(yi);
        }
        let ss = sched.server[idx];
        let y1 = fetch(&hy[0], ss.y1_tick, "server", n)?;
        let y2 = fetch(&hy[1], ss.y2_tick, "server", n)?;
        let (c1, _c2, v) = ve_step(&mut ve, &cfg.ve, t, y1, y2);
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
            flags: 0,
        });
        for i in 0..2 {
            let us = sched.users[i][idx];
            let mut c = fetch(&hc1, us.c_tick, "user", n)?;
            if i == 1 {
                for v in c.iter_mut() {
                    *v = -*v;
                }
            }
            let force = match wds.as_mut() {
                Some(w) => w[i].apply_tick(us.c_tick, c).force,
                None => c,
            };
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
                flags: act.flags,
                po_energy_j: act.po_energy_j,
            };
            if i == 0 {
                tr.user1.push(row);
            } else {
                tr.user2.push(row);
            }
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
        let c = cfg();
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
        let c = cfg();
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

    #[test]
    fn non_causal_and_ragged_schedules_are_errors() {
        let c = cfg();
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
        s.server.pop();
        assert_eq!(replay(&c, &s).unwrap_err(), ReplayError::Length(50, 50, 49));
    }

    /// Rows round-trip to the same schedule.
    #[test]
    fn from_rows_reads_the_recorded_ticks() {
        let c = cfg();
        let s = Schedule::nominal(&c, 40);
        let t = replay(&c, &s).unwrap();
        assert_eq!(Schedule::from_rows(&t.user1, &t.user2, &t.server), s);
    }
}
