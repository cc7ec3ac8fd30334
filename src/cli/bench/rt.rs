//! The 1 kHz real-time loop: lateness of the sleep-then-spin [`Pacer`] against the
//! pure busy-spin baseline ([`busy_spin_baseline`]) over the same duration in the
//! same run, then the pacer again with `SCHED_FIFO` and pinning requested (they are
//! refused without privileges; the figure says what was applied).

use super::{Better, Ctx, Figure};
use anyhow::Result;
use client::pacer::{busy_spin_baseline, LatenessStats, Pacer, PacerConfig};
use std::time::Duration;

/// CPU time of the calling thread, s (`CLOCK_THREAD_CPUTIME_ID`).
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime(2) writes one timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// CPU time over wall time of `f` run on the calling thread, % of one core.
fn cpu_pct<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let (c0, w0) = (thread_cpu_s(), std::time::Instant::now());
    let r = f();
    let (c, w) = (thread_cpu_s() - c0, w0.elapsed().as_secs_f64());
    (r, 100.0 * c / w.max(1e-9))
}

/// (lateness, what was applied, CPU % of one core).
fn paced(ticks: u64, cfg: PacerConfig) -> Result<(LatenessStats, String, f64)> {
    let h = std::thread::Builder::new()
        .name("bench-1khz".into())
        .spawn(move || {
            let mut p = Pacer::new(cfg);
            let mut s = LatenessStats::for_period(p.config().period);
            let ((), cpu) = cpu_pct(|| {
                for _ in 0..ticks {
                    let t = p.wait_next();
                    s.record_tick(&t);
                }
            });
            let a = p.applied();
            let applied = format!(
                "{}, final spin margin {:.0} us; fifo {} (prio {:?}), pinned {:?}{}",
                if p.config().adaptive {
                    "adaptive margin"
                } else {
                    "fixed margin"
                },
                p.spin_margin().as_secs_f64() * 1e6,
                a.fifo,
                a.fifo_priority,
                a.pinned,
                if a.warnings.is_empty() {
                    String::new()
                } else {
                    format!("; refused: {}", a.warnings.join("; "))
                }
            );
            (s, applied, cpu)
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
        .target(
            "ratio <= 2 (or within 3 ticks)",
            Some(s.missed() <= 2 * b.missed() || s.missed() <= b.missed() + 3),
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

/// The CPU cost of a pacer beside the busy spin's.
fn cpu_fig(prefix: &str, pct: f64, base_pct: f64) -> Figure {
    Figure::new(
        &format!("{prefix}_cpu_pct"),
        pct,
        Some(base_pct),
        "% of a core",
        Better::Lower,
        "busy-spin baseline, same run",
    )
    .note("thread CPU time / wall time of the pacing thread (CLOCK_THREAD_CPUTIME_ID)")
}

/// Runs the group.
pub fn run(ctx: &Ctx) -> Result<Vec<Figure>> {
    let secs = if ctx.quick { 3 } else { 30 };
    let ticks = secs * 1000;
    let period = Duration::from_millis(1);
    let (base, base_cpu) = std::thread::scope(|sc| {
        sc.spawn(|| cpu_pct(|| busy_spin_baseline(period, ticks)))
            .join()
    })
    .map_err(|_| anyhow::anyhow!("baseline thread panicked"))?;
    let (plain, applied_plain, cpu_plain) = paced(ticks, PacerConfig::default())?;
    let (fixed, applied_fixed, cpu_fixed) = paced(
        ticks,
        PacerConfig {
            adaptive: false,
            ..PacerConfig::default()
        },
    )?;
    let (rt, applied_rt, cpu_rt) = paced(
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
            "{secs} s at 1 kHz each; default pacer (sleep-then-spin, margin adapted from the measured sleep overshoot, starting at 300 us): {applied_plain}"
        ));
    }
    out.push(cpu_fig("pacer", cpu_plain, base_cpu));
    let mut f = figs("pacer_fixed_300us", &fixed, &base, what);
    if let Some(x) = f.first_mut() {
        x.note = Some(format!("the old fixed 300 us margin: {applied_fixed}"));
    }
    out.extend(f);
    out.push(cpu_fig("pacer_fixed_300us", cpu_fixed, base_cpu));
    let mut r = figs("pacer_fifo_pinned", &rt, &base, what);
    if let Some(f) = r.first_mut() {
        f.note = Some(format!("requested SCHED_FIFO 80 + core 1: {applied_rt}"));
    }
    out.extend(r);
    out.push(cpu_fig("pacer_fifo_pinned", cpu_rt, base_cpu));
    Ok(out)
}
