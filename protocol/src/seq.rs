//! Receive-side sequence tracking: spots lost, duplicated and reordered datagrams.

/// What one received sequence number means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SeqStatus {
    /// Newer than anything seen; `lost` numbers were skipped since the previous newest
    /// (0 for the first packet and for in-order delivery).
    Fresh {
        /// Sequence numbers skipped.
        lost: u64,
    },
    /// Not newer than the newest seen: a duplicate or a reordered, late datagram.
    Stale,
}

/// Tracks the newest sequence number received from one sender.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct SeqTracker {
    newest: Option<u64>,
}

impl SeqTracker {
    /// A tracker that has seen nothing.
    pub const fn new() -> SeqTracker {
        SeqTracker { newest: None }
    }

    /// The newest sequence number seen, if any.
    pub const fn newest(&self) -> Option<u64> {
        self.newest
    }

    /// Records `seq` and classifies it.
    pub fn observe(&mut self, seq: u64) -> SeqStatus {
        match self.newest {
            Some(n) if seq <= n => SeqStatus::Stale,
            Some(n) => {
                self.newest = Some(seq);
                SeqStatus::Fresh { lost: seq - n - 1 }
            }
            None => {
                self.newest = Some(seq);
                SeqStatus::Fresh { lost: 0 }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classifies() {
        let mut t = SeqTracker::new();
        assert_eq!(t.observe(5), SeqStatus::Fresh { lost: 0 });
        assert_eq!(t.observe(6), SeqStatus::Fresh { lost: 0 });
        assert_eq!(t.observe(9), SeqStatus::Fresh { lost: 2 });
        assert_eq!(t.observe(9), SeqStatus::Stale);
        assert_eq!(t.observe(7), SeqStatus::Stale);
        assert_eq!(
            t.observe(u64::MAX),
            SeqStatus::Fresh {
                lost: u64::MAX - 10
            }
        );
        assert_eq!(t.observe(u64::MAX), SeqStatus::Stale);
        assert_eq!(t.newest(), Some(u64::MAX));
    }
}
