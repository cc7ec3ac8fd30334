//! The d = 1 Jury map on the thesis grid by one verdict rule, for counting its
//! instructions with callgrind (repeatable on a shared VM, unlike wall time):
//!
//! ```text
//! cargo build --release -p sim --example map_cost
//! for m in none plain checked; do
//!   valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.$m target/release/examples/map_cost $m
//! done
//! ```
//!
//! `none` evaluates the polynomials only (subtract it), `plain` is the unchecked f64
//! table (the pre-#14 map path), `checked` the certified rule every map uses.

use sim::netloop::LoopConfig;
use sim::plant::{Axis, PlantSpec};
use sim::region::affine::AffineCharPoly;
use sim::region::jury_map::thesis_grid;
use sim::stability::Verdict;

fn main() {
    let mode = std::env::args().nth(1).unwrap_or_else(|| "checked".into());
    let plant = PlantSpec::parse("thesis-x").expect("a known plant");
    let t = LoopConfig::symmetric(plant, 0.01, 1, 1.0, 17.0, 1.0, 0.0, 1.0);
    let grid = thesis_grid();
    let form = AffineCharPoly::new(&t, Axis::X).expect("the thesis loop");
    let mut buf = vec![0.0; form.len()];
    let mut stable = 0usize;
    for &be in &grid.be {
        for &ke in &grid.ke {
            form.eval_into(ke, be, &mut buf);
            let s = match mode.as_str() {
                "checked" => sim::stability::verdict(&buf) == Verdict::Stable,
                "plain" => sim::stability::jury_verdict(&buf) == Verdict::Stable,
                _ => buf[0] > 0.0,
            };
            stable += usize::from(std::hint::black_box(s));
        }
    }
    println!("{mode}: {stable} of {} points", grid.len());
}
