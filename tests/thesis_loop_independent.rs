//! Issue #4, "done when": in a lockstep run of the thesis preset, the `C_x` column of
//! `user1.csv` matches an *independent* simulation of the thesis loop to 1e-9.
//!
//! Independent means that nothing below comes from `sim`:
//! * the plant is the thesis's continuous x-axis transfer function
//!   `Hx(s) = 22.53 s / (s² + 304 s + 304)` (chapter 2) in controllable canonical form,
//!   integrated over each tick by classical RK4 with the force held — a numerical
//!   zero-order hold, where `sim` uses the matrix exponential (4-31)..(4-34);
//! * the cross path, coupling and VE are the thesis's difference equations written
//!   out in scalars: `O_i = X_i − X_j[n−1]` (4-19), (4-20);
//!   `Y_i[n] = Y_i[n−1] + (be + T·Ke)·O_i[n] − be·O_i[n−1]` (4-39);
//!   `V[n] = V[n−1] + T/2·(e[n] + e[n−1])`, `e = Y_1 − Y_2` (4-41); `C_1 = k·V`,
//!   `C_2 = −C_1` (4-27); plant input `Ks·(R_i − C_i)` with `R_1 = +1 N`, `R_2 = −1 N`
//!   from tick 0 (4-3)..(4-8).
//!
//! Thesis preset: T = 0.01 s, k = 10 N/m, Ke = 1 N/m, be = 17 N·s/m, Ks = 1, d = 1.
//! No timing assertions: the run is lockstep and compared tick by tick.
mod common;
use common::{column, run_ok, tmp};

const T: f64 = 0.01;
const K: f64 = 10.0;
const KE: f64 = 1.0;
const BE: f64 = 17.0;
const KS: f64 = 1.0;

/// `Hx(s) = 22.53 s / (s² + 304 s + 304)`: `q' = w`, `w' = −304 q − 304 w + u`,
/// output (velocity, m/s) `22.53 w`.
#[derive(Clone, Copy, Default)]
struct Plant {
    q: f64,
    w: f64,
}

impl Plant {
    fn velocity(&self) -> f64 {
        22.53 * self.w
    }

    /// Advances one tick `T` with the force `u` (N) held, by `substeps` RK4 steps.
    fn hold(&mut self, u: f64, substeps: u32) {
        let h = T / f64::from(substeps);
        let f = |q: f64, w: f64| (w, -304.0 * q - 304.0 * w + u);
        for _ in 0..substeps {
            let (k1q, k1w) = f(self.q, self.w);
            let (k2q, k2w) = f(self.q + h / 2.0 * k1q, self.w + h / 2.0 * k1w);
            let (k3q, k3w) = f(self.q + h / 2.0 * k2q, self.w + h / 2.0 * k2w);
            let (k4q, k4w) = f(self.q + h * k3q, self.w + h * k3w);
            self.q += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
            self.w += h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
        }
    }
}

/// `C_1[n]` (N) of the thesis loop for `ticks` ticks.
fn thesis_loop_c1(ticks: usize, substeps: u32) -> Vec<f64> {
    let (mut p1, mut p2) = (Plant::default(), Plant::default());
    // Previous-tick values: X_j[n−1] (d = 1), O_i[n−1], Y_i[n−1], V[n−1], e[n−1].
    let (mut x1_prev, mut x2_prev) = (0.0, 0.0);
    let (mut o1_prev, mut o2_prev, mut y1_prev, mut y2_prev) = (0.0, 0.0, 0.0, 0.0);
    let (mut v_prev, mut e_prev) = (0.0, 0.0);
    let mut out = Vec::with_capacity(ticks);
    for _ in 0..ticks {
        let (x1, x2) = (p1.velocity(), p2.velocity());
        let o1 = x1 - x2_prev;
        let o2 = x2 - x1_prev;
        let y1 = y1_prev + (BE + T * KE) * o1 - BE * o1_prev;
        let y2 = y2_prev + (BE + T * KE) * o2 - BE * o2_prev;
        let e = y1 - y2;
        let v = v_prev + T / 2.0 * (e + e_prev);
        let c1 = K * v;
        let c2 = -c1;
        out.push(c1);
        let force = |r: f64, c: f64| (KS * (r - c)).clamp(-8.5, 8.5);
        p1.hold(force(1.0, c1), substeps);
        p2.hold(force(-1.0, c2), substeps);
        (x1_prev, x2_prev) = (x1, x2);
        (o1_prev, o2_prev, y1_prev, y2_prev) = (o1, o2, y1, y2);
        (v_prev, e_prev) = (v, e);
    }
    out
}

#[test]
fn the_independent_simulation_is_converged() {
    // Halving the RK4 step changes C_1 by far less than the 1e-9 N tolerance, so a
    // match below is not luck of the integrator.
    let a = thesis_loop_c1(500, 500);
    let b = thesis_loop_c1(500, 1000);
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "RK4 not converged: {worst:e} N");
    // And the loop moves: C_1 leaves 0 and heads for its steady state of 1 N (4-53).
    assert!(b[499] > 0.05 && b[499] < 1.5, "C_1[499] = {}", b[499]);
}

#[test]
fn lockstep_thesis_run_matches_the_independent_thesis_loop() {
    let dir = tmp("independent");
    let text = run_ok(&["run", "--preset", "thesis", "--duration", "5"], &dir);
    assert!(text.contains("replay: holds"), "{text}");
    let net = column(&dir.join("user1.csv"), "C_x");
    assert_eq!(net.len(), 500);
    let ind = thesis_loop_c1(net.len(), 1000);
    let mut worst = 0.0f64;
    for (n, (a, b)) in net.iter().zip(&ind).enumerate() {
        let err = (a - b).abs();
        assert!(
            err <= 1e-9 * b.abs().max(1.0),
            "tick {n}: recorded C_x {a} vs independent {b} (error {err:e} N)"
        );
        worst = worst.max(err);
    }
    println!("max |C_x recorded − independent| over 500 ticks: {worst:e} N");
    let u2 = column(&dir.join("user2.csv"), "C_x");
    for (n, (a, b)) in net.iter().zip(&u2).enumerate() {
        assert_eq!(*a, -b, "tick {n}: C_2 = −C_1 (4-27)");
    }
}
