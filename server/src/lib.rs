//! server crate (filled by the networked-system issue).
