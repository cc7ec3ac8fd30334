//! `check`'s line on the wave scheme's position drift: the drift left at the end of
//! the recorded run, and what the same schedule leaves with the drift correction
//! off (a replay), so a reader sees what the correction removed.

use sim::netloop::record::{ServerRow, UserRow, FLAG_WAVE_ZERO};
use sim::netloop::replay::{replay_corrected, Schedule};
use sim::netloop::scheme::wave::position_drift_m;
use sim::netloop::scheme::wave_drift::WaveCorrection;
use sim::netloop::scheme::Scheme;
use sim::netloop::LoopConfig;

/// The drift line for a wave run (None for the other schemes or an empty
/// recording): per user the drift at the end on the first active axis (m), the
/// ticks that applied zero waves and those that applied a correction, and the drift
/// of the replay without the correction (when it replays).
pub fn line(
    cfg: &LoopConfig,
    wd: Option<sim::netloop::watchdog::WatchdogConfig>,
    shaping: Option<sim::device::safety::ShapingLimits>,
    u1: &[UserRow],
    u2: &[UserRow],
    sv: &[ServerRow],
) -> Option<String> {
    if !matches!(cfg.scheme, Scheme::Wave { .. }) {
        return None;
    }
    let n = u1.len().min(u2.len()).min(sv.len());
    if n == 0 {
        return None;
    }
    let axis = (0..3).find(|&a| cfg.axes[a])?;
    let d = cfg.effective_delays();
    let end = |a: &[UserRow], b: &[UserRow], d: usize| {
        position_drift_m(cfg.period_s, a, b, d, axis)
            .last()
            .copied()
            .unwrap_or(0.0)
    };
    let (u1, u2, sv) = (&u1[..n], &u2[..n], &sv[..n]);
    let on = [end(u1, u2, d[0]), end(u2, u1, d[1])];
    let count =
        |rows: &[UserRow], f: &dyn Fn(&UserRow) -> bool| rows.iter().filter(|r| f(r)).count();
    let zeroed = [u1, u2].map(|r| count(r, &|r| r.flags & FLAG_WAVE_ZERO != 0));
    let corrected = [u1, u2].map(|r| {
        count(r, &|r| {
            r.wave_du.iter().chain(&r.wave_dv).any(|v| *v != 0.0)
        })
    });
    let (sched, _) = Schedule::from_recording(u1, u2, sv);
    let off = replay_corrected(cfg, &sched, wd, shaping, WaveCorrection::Off)
        .ok()
        .map(|t| [end(&t.user1, &t.user2, d[0]), end(&t.user2, &t.user1, d[1])]);
    let mm = |v: f64| format!("{:+.3e} mm", v * 1e3);
    Some(format!(
        "wave position drift at the end: user 1 {}, user 2 {} ({} and {} ticks zeroed, {} and {} corrected){}",
        mm(on[0]),
        mm(on[1]),
        zeroed[0],
        zeroed[1],
        corrected[0],
        corrected[1],
        match off {
            Some(o) => format!("; without the drift correction (replayed): {}, {}", mm(o[0]), mm(o[1])),
            None => String::new(),
        }
    ))
}
