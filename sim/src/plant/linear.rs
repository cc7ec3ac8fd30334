//! A linear SISO plant, ZOH-discretized once, stepped per tick without allocation.

use crate::lti::{zoh_ss, Ss, Tf};
use crate::plant::Device;

/// A ZOH-discretized strictly proper SISO plant: `x[n+1] = Φ x[n] + Γ u[n]`,
/// `y[n] = C x[n]`. For a velocity/force transfer function, `u` is a force in N and
/// `y` a velocity in m/s.
#[derive(Debug, Clone)]
pub struct LinearPlant {
    n: usize,
    phi: Vec<f64>,
    gamma: Vec<f64>,
    c: Vec<f64>,
    x: Vec<f64>,
    scratch: Vec<f64>,
}

impl LinearPlant {
    /// Discretizes `tf` (in `s`, strictly proper) with period `period_s`.
    /// Returns `None` for an improper or not strictly proper `tf`.
    pub fn new(tf: &Tf, period_s: f64) -> Option<LinearPlant> {
        if !tf.is_strictly_proper() {
            return None;
        }
        let ss = Ss::from_tf(tf)?;
        let z = zoh_ss(&ss, period_s);
        let n = ss.order();
        let mut phi = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                phi[i * n + j] = z.phi[(i, j)];
            }
        }
        Some(LinearPlant {
            n,
            phi,
            gamma: z.gamma.iter().copied().collect(),
            c: z.c.iter().copied().collect(),
            x: vec![0.0; n],
            scratch: vec![0.0; n],
        })
    }

    /// State dimension.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Output sample `y[n] = C x[n]` (m/s for a velocity plant).
    ///
    /// Orders 1 to 4 run a loop of fixed length (unrolled by the compiler); every
    /// order performs the same operations in the same order, so results are
    /// identical bit for bit.
    #[inline(always)]
    pub fn output(&self) -> f64 {
        match self.n {
            1 => self.output_n::<1>(),
            2 => self.output_n::<2>(),
            3 => self.output_n::<3>(),
            4 => self.output_n::<4>(),
            _ => self.output_dyn(),
        }
    }

    #[inline(always)]
    fn output_n<const N: usize>(&self) -> f64 {
        let (c, x) = (&self.c[..N], &self.x[..N]);
        let mut y = 0.0;
        for i in 0..N {
            y += c[i] * x[i];
        }
        y
    }

    fn output_dyn(&self) -> f64 {
        let mut y = 0.0;
        for i in 0..self.n {
            y += self.c[i] * self.x[i];
        }
        y
    }

    /// Advances one tick with input `u` (N) held (fixed-length loops for orders 1
    /// to 4, see [`output`](Self::output)).
    #[inline(always)]
    pub fn step(&mut self, u: f64) {
        match self.n {
            1 => self.step_n::<1>(u),
            2 => self.step_n::<2>(u),
            3 => self.step_n::<3>(u),
            4 => self.step_n::<4>(u),
            _ => self.step_dyn(u),
        }
    }

    #[inline(always)]
    fn step_n<const N: usize>(&mut self, u: f64) {
        let mut next = [0.0; N];
        {
            let (phi, gamma, x) = (&self.phi[..N * N], &self.gamma[..N], &self.x[..N]);
            for i in 0..N {
                let mut acc = gamma[i] * u;
                for j in 0..N {
                    acc += phi[i * N + j] * x[j];
                }
                next[i] = acc;
            }
        }
        self.x[..N].copy_from_slice(&next);
    }

    fn step_dyn(&mut self, u: f64) {
        let n = self.n;
        for i in 0..n {
            let row = &self.phi[i * n..(i + 1) * n];
            let mut acc = self.gamma[i] * u;
            for j in 0..n {
                acc += row[j] * self.x[j];
            }
            self.scratch[i] = acc;
        }
        std::mem::swap(&mut self.x, &mut self.scratch);
    }

    /// Current state vector.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// Overwrites the state (used to probe the loop's state matrix).
    pub fn set_state(&mut self, x: &[f64]) {
        self.x.copy_from_slice(x);
    }
}

/// Up to three independent linear plants, one per active Cartesian axis.
#[derive(Debug, Clone)]
pub struct LinearDevice {
    axes: [Option<LinearPlant>; 3],
}

impl LinearDevice {
    /// Builds from one optional plant per axis (`None` = inactive axis).
    pub fn new(axes: [Option<LinearPlant>; 3]) -> LinearDevice {
        LinearDevice { axes }
    }

    /// The plant of an axis, if active.
    pub fn axis(&self, i: usize) -> Option<&LinearPlant> {
        self.axes[i].as_ref()
    }

    /// Mutable access to the plant of an axis, if active.
    pub fn axis_mut(&mut self, i: usize) -> Option<&mut LinearPlant> {
        self.axes[i].as_mut()
    }
}

impl Device for LinearDevice {
    #[inline(always)]
    fn velocity(&self) -> [f64; 3] {
        // Constant indices (no loop), so the result stays in registers; a `match`
        // rather than a `map_or` closure, which the compiler left as a call (11 % of
        // the offline loop's time under perf).
        #[inline(always)]
        fn out(p: &Option<LinearPlant>) -> f64 {
            match p {
                Some(p) => p.output(),
                None => 0.0,
            }
        }
        [out(&self.axes[0]), out(&self.axes[1]), out(&self.axes[2])]
    }

    #[inline(always)]
    fn step(&mut self, force_n: [f64; 3]) {
        let [a, b, c] = &mut self.axes;
        if let Some(p) = a {
            p.step(force_n[0]);
        }
        if let Some(p) = b {
            p.step(force_n[1]);
        }
        if let Some(p) = c {
            p.step(force_n[2]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_response_of_first_order_is_exact() {
        // 1/(s+1): y[n] = 1 - e^{-nT} for a unit step.
        let mut p = LinearPlant::new(&Tf::s(&[1.0], &[1.0, 1.0]), 0.1).unwrap();
        for n in 0..50 {
            let expect = 1.0 - (-0.1 * n as f64).exp();
            assert!((p.output() - expect).abs() < 1e-12, "n={n}");
            p.step(1.0);
        }
    }

    #[test]
    fn rejects_biproper() {
        assert!(LinearPlant::new(&Tf::s(&[1.0, 1.0], &[1.0, 2.0]), 0.01).is_none());
    }
}
