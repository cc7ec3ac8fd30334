//! The 1 kHz real-time loop: lateness of the sleep-then-spin [`Pacer`] against the
//! pure busy-spin baseline ([`busy_spin_baseline`]) over the same duration in the
//! same run, then the pacer again with `SCHED_FIFO` and pinning requested (they are
//! refused without privileges; the figure says what was applied).

use super::{Better, Ctx, Figure};
use anyhow::Result;
use client::pacer::{busy_spin_baseline, LatenessStats, Pacer, PacerConfig};
use std::time::Duration;

fn paced(ticks: u64, cfg: PacerConfig) -> Result<(LatenessStats, String)> {
    let h = std::thread::Builder::new()
        .name("bench-1khz".into())
        .spawn(move || {
            let mut p = Pacer::new(cfg);
            let mut s = LatenessStats::for_period(p.config().period);
            for _ in 0..ticks {
                let t = p.wait_next();
                s.record_tick(&t);
            }
            let a = p.applied();
            let applied = format!(
                "fifo {} (prio {:?}), pinned {:?}{}",
                a.fifo,
                a.fifo_priority,
                a.pinned,
                if a.warnings.is_empty() {
                    String::new()
                } else {
                    format!("; refused: {}", a.warnings.join("; "))
                }
            );
            (s, applied)
        })?;
    h.join()
        .map_err(|_| anyhow::anyhow!("pacer thread panicked"))
}

fn figs(prefix: &str, s: &LatenessStats, b: &LatenessStats, what: &str) -> Vec<Figure> {
    vec![
        Figure::new(
            &format!("{prefix}_late_p50_us"),
            s.p50_us(),
            Some(b.p50_us()),
            "us",
            Better::Lower,
            what,
        ),
        Figure::new(
            &format!("{prefix}_late_p99_us"),
            s.p99_us(),
            Some(b.p99_us()),
            "us",
            Better::Lower,
            what,
        )
        .target(
            "ratio <= 2 (or within 1 us bucket)",
            Some(s.p99_us() <= 2.0 * b.p99_us() || s.p99_us() - b.p99_us() <= 1.0),
        ),
        Figure::new(
            &format!("{prefix}_late_p999_us"),
            s.p999_us(),
            Some(b.p999_us()),
            "us",
            Better::Lower,
            what,
        ),
        Figure::new(
            &format!("{prefix}_late_max_us"),
            s.max_us(),
            Some(b.max_us()),
            "us",
            Better::Lower,
            what,
        ),
        Figure::new(
            &format!("{prefix}_missed"),
            s.missed() as f64,
            Some(b.missed() as f64),
            "ticks",
            Better::Lower,
            what,
        )
        .note(format!(
            "of {} ticks; skipped deadlines {} (baseline {}); miss = > T/2 late",
            s.count(),
            s.skipped(),
            b.skipped()
        )),
        Figure::new(
            &format!("{prefix}_largest_stall_us"),
            s.max_stall_us(),
            Some(b.max_stall_us()),
            "us",
            Better::Lower,
            what,
        ),
    ]
}

/// Runs the group.
pub fn run(ctx: &Ctx) -> Result<Vec<Figure>> {
    let secs = if ctx.quick { 3 } else { 30 };
    let ticks = secs * 1000;
    let period = Duration::from_millis(1);
    let base = busy_spin_baseline(period, ticks);
    let (plain, applied_plain) = paced(ticks, PacerConfig::default())?;
    let (rt, applied_rt) = paced(
        ticks,
        PacerConfig {
            realtime_priority: Some(80),
            pin_core: Some(1),
            ..PacerConfig::default()
        },
    )?;
    let what = "busy-spin baseline, same run";
    let mut out = figs("pacer", &plain, &base, what);
    if let Some(f) = out.first_mut() {
        f.note = Some(format!(
            "{secs} s at 1 kHz each; default pacer (sleep-then-spin, 300 us margin): {applied_plain}"
        ));
    }
    let mut r = figs("pacer_fifo_pinned", &rt, &base, what);
    if let Some(f) = r.first_mut() {
        f.note = Some(format!("requested SCHED_FIFO 80 + core 1: {applied_rt}"));
    }
    out.extend(r);
    Ok(out)
}
