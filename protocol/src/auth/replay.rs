//! The anti-replay window of RFC 6347 §4.1.2.6 on the header's `seq`: the newest
//! accepted number and a 64-bit bitmap of the 64 numbers up to it. [`ReplayWindow::check`]
//! runs before the MAC (it is cheap and rejects duplicates); [`ReplayWindow::accept`]
//! runs only after the MAC verified, so forged packets never move the window.

/// Width of the window, entries: the newest accepted number and the 63 below it. A
/// packet up to `WINDOW - 1` = 63 numbers older than the newest accepted one is still
/// accepted once; one 64 or more older is refused (an earlier comment said "up to this
/// many", one too many).
pub const WINDOW: u64 = 64;

/// Why a sequence number is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, thiserror::Error)]
pub enum Replay {
    /// Already accepted.
    #[error("duplicate sequence number")]
    Duplicate,
    /// Older than the window's left edge.
    #[error("sequence number older than the window")]
    TooOld,
}

/// Accepted sequence numbers of one sender, in a 64-entry window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReplayWindow {
    /// Newest accepted number (the window's right edge), if any.
    top: Option<u64>,
    /// Bit i set: `top - i` was accepted.
    bits: u64,
}

impl ReplayWindow {
    /// A window that has accepted nothing.
    pub const fn new() -> ReplayWindow {
        ReplayWindow { top: None, bits: 0 }
    }

    /// The newest accepted sequence number.
    pub const fn top(&self) -> Option<u64> {
        self.top
    }

    /// Is `seq` newer than everything accepted (beyond the right edge)?
    pub fn is_beyond(&self, seq: u64) -> bool {
        self.top.is_none_or(|t| seq > t)
    }

    /// Would `seq` be accepted? Does not change the window.
    pub fn check(&self, seq: u64) -> Result<(), Replay> {
        let Some(top) = self.top else { return Ok(()) };
        if seq > top {
            return Ok(());
        }
        let age = top - seq;
        if age >= WINDOW {
            return Err(Replay::TooOld);
        }
        if self.bits & (1u64 << age) != 0 {
            Err(Replay::Duplicate)
        } else {
            Ok(())
        }
    }

    /// Marks `seq` accepted (call after the MAC verified and [`check`](Self::check)
    /// passed); moves the right edge when `seq` is newer.
    pub fn accept(&mut self, seq: u64) {
        match self.top {
            None => {
                self.top = Some(seq);
                self.bits = 1;
            }
            Some(top) if seq > top => {
                let shift = seq - top;
                self.bits = if shift >= WINDOW {
                    0
                } else {
                    self.bits << shift
                };
                self.bits |= 1;
                self.top = Some(seq);
            }
            Some(top) => {
                let age = top - seq;
                if age < WINDOW {
                    self.bits |= 1u64 << age;
                }
            }
        }
    }

    /// [`check`](Self::check) then [`accept`](Self::accept).
    pub fn check_and_accept(&mut self, seq: u64) -> Result<(), Replay> {
        self.check(seq)?;
        self.accept(seq);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc6347_semantics() {
        let mut w = ReplayWindow::new();
        assert_eq!(w.check_and_accept(100), Ok(()));
        assert_eq!(w.check(100), Err(Replay::Duplicate));
        assert_eq!(w.check_and_accept(99), Ok(()));
        assert_eq!(w.check(99), Err(Replay::Duplicate));
        assert_eq!(w.check_and_accept(37), Ok(())); // age 63: last slot in the window
        assert_eq!(w.check(36), Err(Replay::TooOld)); // age 64
        assert_eq!(w.check_and_accept(200), Ok(()));
        assert_eq!(w.check(100), Err(Replay::TooOld));
        assert_eq!(w.check_and_accept(150), Ok(()));
        assert_eq!(w.check(150), Err(Replay::Duplicate));
        assert_eq!(w.top(), Some(200));
        assert!(w.is_beyond(201) && !w.is_beyond(200));
        assert_eq!(w.check_and_accept(u64::MAX), Ok(()));
        assert_eq!(w.check(u64::MAX), Err(Replay::Duplicate));
        assert_eq!(w.check(0), Err(Replay::TooOld));
    }

    #[test]
    fn check_alone_does_not_move_the_window() {
        let mut w = ReplayWindow::new();
        w.accept(5);
        assert_eq!(w.check(1000), Ok(()));
        assert_eq!(w.top(), Some(5));
        assert_eq!(w.check_and_accept(4), Ok(()));
    }
}
