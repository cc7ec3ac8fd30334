//! Best-effort real-time settings for the calling thread: `SCHED_FIFO`, CPU
//! pinning and a 1 ns timer slack (Linux only). Every failure becomes a
//! warning string; nothing here fails hard.

/// Real-time settings that actually took effect on the pacer's thread.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AppliedRt {
    /// `true` if the thread now runs under `SCHED_FIFO`.
    pub fifo: bool,
    /// The `SCHED_FIFO` priority in effect (after clamping to the range the
    /// kernel allows, normally 1–99), if `fifo`.
    pub fifo_priority: Option<i32>,
    /// The CPU core the thread is pinned to, if pinning succeeded.
    pub pinned: Option<usize>,
    /// One human-readable line per setting that was requested but not (or
    /// not exactly) applied. Already logged with `tracing::warn!`.
    pub warnings: Vec<String>,
}

/// Applies the requested settings to the calling thread.
pub(crate) fn apply(realtime_priority: Option<i32>, pin_core: Option<usize>) -> AppliedRt {
    let mut out = AppliedRt::default();
    imp::reduce_timer_slack(&mut out);
    if let Some(core) = pin_core {
        imp::pin(core, &mut out);
    }
    if let Some(prio) = realtime_priority {
        imp::set_fifo(prio, &mut out);
    }
    out
}

#[cfg(target_os = "linux")]
mod imp {
    use super::AppliedRt;
    use std::io;

    fn describe(err: &io::Error) -> String {
        if err.raw_os_error() == Some(libc::EPERM) {
            format!("{err} (needs CAP_SYS_NICE or an RLIMIT_RTPRIO allowance)")
        } else {
            err.to_string()
        }
    }

    /// Timer slack (default 50 µs for normal threads) delays every
    /// `thread::sleep` wake-up; 1 ns makes sleeps as precise as the kernel
    /// allows. Harmless if it fails (the spin margin absorbs it).
    pub(super) fn reduce_timer_slack(out: &mut AppliedRt) {
        // SAFETY: PR_SET_TIMERSLACK takes one integer argument and only
        // affects the calling thread.
        let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
        if rc != 0 {
            let err = io::Error::last_os_error();
            out.warnings
                .push(format!("pacer: could not reduce timer slack: {err}"));
        }
    }

    pub(super) fn pin(core: usize, out: &mut AppliedRt) {
        let limit = libc::CPU_SETSIZE as usize;
        if core >= limit {
            out.warnings.push(format!(
                "pacer: cannot pin to core {core}: outside cpu_set_t (max {})",
                limit - 1
            ));
            return;
        }
        // SAFETY: cpu_set_t is plain data; zeroed is the empty set and
        // CPU_SET is in bounds (checked above). pid 0 = calling thread.
        let rc = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_ZERO(&mut set);
            libc::CPU_SET(core, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
        };
        if rc == 0 {
            out.pinned = Some(core);
        } else {
            let err = io::Error::last_os_error();
            out.warnings.push(format!(
                "pacer: could not pin to core {core}: {}; running unpinned",
                describe(&err)
            ));
        }
    }

    pub(super) fn set_fifo(prio: i32, out: &mut AppliedRt) {
        // SAFETY: plain syscalls without pointers.
        let (min, max) = unsafe {
            (
                libc::sched_get_priority_min(libc::SCHED_FIFO),
                libc::sched_get_priority_max(libc::SCHED_FIFO),
            )
        };
        let mut effective = prio;
        if min >= 0 && max >= min && !(min..=max).contains(&prio) {
            effective = prio.clamp(min, max);
            out.warnings.push(format!(
                "pacer: SCHED_FIFO priority {prio} outside {min}..={max}; using {effective}"
            ));
        }
        let param = libc::sched_param {
            sched_priority: effective,
        };
        // SAFETY: `param` is a valid sched_param for the duration of the
        // call; pid 0 = calling thread.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if rc == 0 {
            out.fifo = true;
            out.fifo_priority = Some(effective);
        } else {
            let err = io::Error::last_os_error();
            out.warnings.push(format!(
                "pacer: could not set SCHED_FIFO priority {effective}: {}; \
                 staying on the default scheduler",
                describe(&err)
            ));
        }
    }
}

#[cfg(not(target_os = "linux"))]
mod imp {
    use super::AppliedRt;

    pub(super) fn reduce_timer_slack(_out: &mut AppliedRt) {}

    pub(super) fn pin(core: usize, out: &mut AppliedRt) {
        out.warnings.push(format!(
            "pacer: CPU pinning (core {core}) is only implemented on Linux"
        ));
    }

    pub(super) fn set_fifo(prio: i32, out: &mut AppliedRt) {
        out.warnings.push(format!(
            "pacer: SCHED_FIFO (priority {prio}) is only implemented on Linux"
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `f` on a throw-away thread so the test harness thread keeps its
    /// scheduling settings.
    fn on_thread<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
        std::thread::spawn(f).join().expect("thread panicked")
    }

    #[test]
    fn nothing_requested_applies_nothing() {
        let a = on_thread(|| apply(None, None));
        assert!(!a.fifo);
        assert_eq!(a.fifo_priority, None);
        assert_eq!(a.pinned, None);
    }

    #[test]
    fn impossible_core_warns_instead_of_failing() {
        let a = on_thread(|| apply(None, Some(1 << 20)));
        assert_eq!(a.pinned, None);
        assert!(a.warnings.iter().any(|w| w.contains("pin")), "{a:?}");
    }

    #[test]
    fn requests_either_apply_or_warn() {
        // Whether this succeeds depends on privileges; both outcomes are fine
        // as long as they are reported consistently.
        let a = on_thread(|| apply(Some(10), Some(0)));
        assert!(a.pinned == Some(0) || a.warnings.iter().any(|w| w.contains("pin")));
        assert!(a.fifo || a.warnings.iter().any(|w| w.contains("SCHED_FIFO")));
        assert_eq!(a.fifo, a.fifo_priority.is_some());
    }

    #[test]
    fn out_of_range_priority_is_clamped_or_warned() {
        let a = on_thread(|| apply(Some(1000), None));
        assert!(a.warnings.iter().any(|w| w.contains("SCHED_FIFO")), "{a:?}");
        if let Some(p) = a.fifo_priority {
            assert!(p < 1000);
        }
    }
}
