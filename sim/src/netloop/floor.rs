//! A benchmark floor: the two-user loop hand-inlined for one configuration (x
//! axis, d = 1, spring VE, constant forces), with every state in fixed-size arrays
//! and no rows. Not used by any run: `hapticnet bench` and the criterion benches
//! time [`super::LoopState`] against it.

use super::LoopConfig;
use crate::lti::{zoh_ss, Ss};
use crate::plant::Axis;

/// Largest plant order of the inlined baseline.
pub const MAX_N: usize = 8;

/// The inlined loop: both plants as fixed arrays, d = 1, spring VE, step forces.
/// Computes X₁ and C₁ exactly as [`super::LoopState::step`] does (checked bit for
/// bit by a test) but on the x axis only, with no rows.
pub struct InlinedLoop {
    n: usize,
    phi: [[f64; MAX_N]; MAX_N],
    gamma: [f64; MAX_N],
    c: [f64; MAX_N],
    x: [[f64; MAX_N]; 2],
    prev_x: [f64; 2],
    y_prev: [f64; 2],
    o_prev: [f64; 2],
    v_prev: f64,
    e_prev: f64,
    ke: f64,
    be: f64,
    k: f64,
    b: f64,
    t: f64,
    ks: f64,
    r: [f64; 2],
}

impl InlinedLoop {
    /// The loop of `cfg` (x axis of user 1's plant for both users, d = 1, spring
    /// VE, step forces ±1 N: the symmetric default session). Returns None for a
    /// plant that is not strictly proper or of order above [`MAX_N`].
    pub fn new(cfg: &LoopConfig) -> Option<InlinedLoop> {
        let tf = cfg.plants[0].velocity_tf_on(Axis::X);
        let ss = Ss::from_tf(&tf)?;
        let z = zoh_ss(&ss, cfg.period_s);
        let n = ss.order();
        if n > MAX_N {
            return None;
        }
        let mut phi = [[0.0; MAX_N]; MAX_N];
        let mut gamma = [0.0; MAX_N];
        let mut c = [0.0; MAX_N];
        for i in 0..n {
            for (j, p) in phi[i].iter_mut().enumerate().take(n) {
                *p = z.phi[(i, j)];
            }
            gamma[i] = z.gamma[i];
            c[i] = z.c[i];
        }
        Some(InlinedLoop {
            n,
            phi,
            gamma,
            c,
            x: [[0.0; MAX_N]; 2],
            prev_x: [0.0; 2],
            y_prev: [0.0; 2],
            o_prev: [0.0; 2],
            v_prev: 0.0,
            e_prev: 0.0,
            ke: cfg.couplings[0].ke,
            be: cfg.couplings[0].be,
            k: cfg.ve.k,
            b: cfg.ve.b,
            t: cfg.period_s,
            ks: cfg.ks,
            r: [1.0, -1.0],
        })
    }

    /// The discrete plant and loop constants, for a baseline in another language:
    /// `phi` (n × n, row-major), `gamma`, `c`, and Ke, be, k, b, T, Ks.
    pub fn constants(&self) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>, [f64; 6]) {
        let n = self.n;
        (
            (0..n).map(|i| self.phi[i][..n].to_vec()).collect(),
            self.gamma[..n].to_vec(),
            self.c[..n].to_vec(),
            [self.ke, self.be, self.k, self.b, self.t, self.ks],
        )
    }

    /// One tick; returns (X₁, C₁).
    #[inline(always)]
    pub fn step(&mut self) -> (f64, f64) {
        let n = self.n;
        let mut xs = [0.0; 2];
        for (u, x) in xs.iter_mut().enumerate() {
            let mut y = 0.0;
            for i in 0..n {
                y += self.c[i] * self.x[u][i];
            }
            *x = y;
        }
        let xj = self.prev_x;
        self.prev_x = xs;
        let g = self.be + self.t * self.ke;
        let o1 = xs[0] - xj[1];
        let o2 = xs[1] - xj[0];
        let y1 = self.y_prev[0] + g * o1 - self.be * self.o_prev[0];
        let y2 = self.y_prev[1] + g * o2 - self.be * self.o_prev[1];
        self.y_prev = [y1, y2];
        self.o_prev = [o1, o2];
        let e = y1 - y2;
        let v = self.v_prev + self.t / 2.0 * (e + self.e_prev);
        let c1 = self.k * v + self.b * (v - self.v_prev) / self.t;
        let c2 = -c1;
        self.e_prev = e;
        self.v_prev = v;
        for (u, c) in [c1, c2].into_iter().enumerate() {
            let f = self.ks * (self.r[u] - c);
            let mut nx = [0.0; MAX_N];
            for (i, out) in nx.iter_mut().enumerate().take(n) {
                let mut acc = self.gamma[i] * f;
                for j in 0..n {
                    acc += self.phi[i][j] * self.x[u][j];
                }
                *out = acc;
            }
            self.x[u] = nx;
        }
        (xs[0], c1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::netloop::LoopState;
    use crate::plant::PlantSpec;

    #[test]
    fn same_bits_as_loop_state() {
        let p = PlantSpec::parse("thesis-x").unwrap();
        let c = LoopConfig::symmetric(p, 0.001, 1, 1.0, 17.0, 10.0, 0.0, 1.0);
        let mut a = LoopState::new(&c).unwrap();
        let mut b = InlinedLoop::new(&c).unwrap();
        for _ in 0..20_000 {
            let o = a.step();
            let (x, c1) = b.step();
            assert_eq!(o.user1.x[0].to_bits(), x.to_bits());
            assert_eq!(o.user1.c[0].to_bits(), c1.to_bits());
        }
    }
}
