//! # sim — the sans-IO core of hapticnet
//!
//! Everything here is pure computation: no sockets, no files, no clocks. Every
//! per-tick function takes its tick number and state explicitly, so the same code runs
//! in the offline simulator and, split across processes, in the networked system.

pub mod lti;
pub mod phantom;
