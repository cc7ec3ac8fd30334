//! Helpers shared by sim's integration tests.
#![allow(dead_code)]

use sim::netloop::scheme::Scheme;
use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};

/// `run`'s design for d = 1 (T = 1 ms, k = 10 N/m, Ke = 1300 N/m, be = 33 N·s/m),
/// symmetric, at delay `d` (ticks), with `scheme`; no force clamp.
pub fn run_design(d: usize, scheme: Scheme) -> LoopConfig {
    let mut c = LoopConfig::symmetric(
        PlantSpec::Thesis(Axis::X),
        0.001,
        d,
        1300.0,
        33.0,
        10.0,
        0.0,
        1.0,
    );
    c.scheme = scheme;
    c
}
