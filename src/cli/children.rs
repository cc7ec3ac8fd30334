//! Child processes die with the command that spawned them (issue #13, "Orphans"):
//! killing or SIGTERM-ing `hapticnet run` used to leave its server running forever.
//!
//! * **kill -9 of the parent.** Each child asks the kernel for SIGTERM when its
//!   parent dies (`PR_SET_PDEATHSIG`, set between fork and exec). SIGTERM, not
//!   SIGKILL, so a server still flushes its recordings and `session.json`. The
//!   signal follows the *thread* that forked, so children are spawned from the main
//!   thread; and if the parent died before the child's `prctl`, the child sees a new
//!   parent pid and exits at once.
//! * **SIGINT / SIGTERM of the parent.** [`catch_stop_signals`] installs a handler
//!   that only records the signal (async-signal-safe); the parent's wait loop polls
//!   [`stop_signal`] and forwards SIGTERM to every child, waits for them and exits
//!   non-zero. Children stay in the parent's process group, so a terminal's Ctrl-C
//!   reaches them directly as well.

use std::os::unix::process::CommandExt;
use std::process::Command;
use std::sync::atomic::{AtomicI32, Ordering};

/// The last SIGINT/SIGTERM received (0: none).
static STOP: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_stop(sig: libc::c_int) {
    STOP.store(sig, Ordering::SeqCst);
}

/// Makes `cmd`'s child receive SIGTERM when this process dies (module docs).
pub fn die_with_parent(cmd: &mut Command) -> &mut Command {
    let parent = std::process::id() as libc::pid_t;
    // SAFETY: the closure runs between fork and exec and calls only prctl(2),
    // getppid(2) and _exit(2), which are async-signal-safe; it allocates nothing.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            if libc::getppid() != parent {
                libc::_exit(1); // the parent is already gone
            }
            Ok(())
        })
    }
}

/// Records SIGINT and SIGTERM instead of dying at once, so that the caller can
/// stop its children first ([`stop_signal`]).
pub fn catch_stop_signals() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: sigaction(2) with a zeroed, then filled, struct; the handler only
        // stores to an atomic (async-signal-safe).
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_stop as extern "C" fn(libc::c_int) as usize;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// The SIGINT/SIGTERM received since [`catch_stop_signals`], if any.
pub fn stop_signal() -> Option<i32> {
    match STOP.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Sends SIGTERM to `child` (if it still runs).
pub fn terminate(child: &std::process::Child) {
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
}
