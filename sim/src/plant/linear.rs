//! A linear SISO plant, discretized once (zero-order hold, or first-order hold for an
//! input that varies linearly across each tick), stepped per tick without allocation.

use crate::lti::{foh_ss, zoh_ss, Ss, Tf};
use crate::plant::Device;

/// A discretized strictly proper SISO plant: `x[n+1] = Φ x[n] + Γ u[n]`,
/// `y[n] = C x[n]` (ZOH, [`LinearPlant::new`]), or with the first-order-hold term
/// `+ Γ1 (u[n+1] − u[n])` as well ([`LinearPlant::new_first_order_hold`],
/// [`LinearPlant::step_ramped`]). For a velocity/force transfer function, `u` is a
/// force in N and `y` a velocity in m/s.
#[derive(Debug, Clone)]
pub struct LinearPlant {
    n: usize,
    phi: Vec<f64>,
    gamma: Vec<f64>,
    /// `Γ1` of the first-order hold; empty for a ZOH-only plant.
    gamma1: Vec<f64>,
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
            gamma1: Vec::new(),
            c: z.c.iter().copied().collect(),
            x: vec![0.0; n],
            scratch: vec![0.0; n],
        })
    }

    /// Discretizes `tf` (in `s`, strictly proper) with period `period_s` for an input
    /// that may vary linearly across each tick: Φ, Γ0 and Γ1 from one augmented
    /// matrix exponential ([`foh_ss`]). [`step`](Self::step) still holds the input;
    /// [`step_ramped`](Self::step_ramped) adds the ramp. Φ and Γ0 equal the ZOH ones to
    /// rounding (about 1e-16 relative), not bit for bit, so the default loop keeps
    /// [`LinearPlant::new`]. Returns `None` for an improper or not strictly proper `tf`.
    pub fn new_first_order_hold(tf: &Tf, period_s: f64) -> Option<LinearPlant> {
        if !tf.is_strictly_proper() {
            return None;
        }
        let ss = Ss::from_tf(tf)?;
        let f = foh_ss(&ss, period_s);
        let n = ss.order();
        let mut phi = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                phi[i * n + j] = f.phi[(i, j)];
            }
        }
        Some(LinearPlant {
            n,
            phi,
            gamma: f.gamma0.iter().copied().collect(),
            gamma1: f.gamma1.iter().copied().collect(),
            c: f.c.iter().copied().collect(),
            x: vec![0.0; n],
            scratch: vec![0.0; n],
        })
    }

    /// True when the plant was built with [`new_first_order_hold`](Self::new_first_order_hold).
    pub fn has_first_order_hold(&self) -> bool {
        !self.gamma1.is_empty()
    }

    /// Advances one tick with an input that goes linearly from `u` (N) at the tick's
    /// start to `u + du` (N) at its end: `x ← Φx + Γ0·u + Γ1·du`. On a ZOH-only plant
    /// (no Γ1) the ramp cannot be represented and `du` is ignored: the loop builds
    /// first-order-hold plants whenever it asks for ramps
    /// ([`crate::netloop::ForceHold::Linear`]).
    pub fn step_ramped(&mut self, u: f64, du: f64) {
        if self.gamma1.is_empty() {
            self.step(u);
            return;
        }
        let n = self.n;
        for i in 0..n {
            let row = &self.phi[i * n..(i + 1) * n];
            let mut acc = self.gamma[i] * u + self.gamma1[i] * du;
            for j in 0..n {
                acc += row[j] * self.x[j];
            }
            self.scratch[i] = acc;
        }
        std::mem::swap(&mut self.x, &mut self.scratch);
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

impl LinearDevice {
    /// Advances every active axis one tick with a force going linearly from
    /// `force_n` to `force_n + ramp_n` (N per axis) across the tick
    /// ([`LinearPlant::step_ramped`]).
    pub fn step_ramped(&mut self, force_n: [f64; 3], ramp_n: [f64; 3]) {
        for (a, p) in self.axes.iter_mut().enumerate() {
            if let Some(p) = p {
                p.step_ramped(force_n[a], ramp_n[a]);
            }
        }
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

    /// The first-order-hold plant under a held input follows the ZOH plant to
    /// rounding, and under a ramp follows `y(t) = t − 1 + e^{−t}` of 1/(s + 1).
    #[test]
    fn first_order_hold_plant_follows_the_ramp() {
        let tf = Tf::s(&[1.0], &[1.0, 1.0]);
        let t = 0.1;
        let mut f = LinearPlant::new_first_order_hold(&tf, t).unwrap();
        let mut z = LinearPlant::new(&tf, t).unwrap();
        assert!(f.has_first_order_hold() && !z.has_first_order_hold());
        for _ in 0..50 {
            f.step_ramped(1.0, 0.0);
            z.step(1.0);
            assert!((f.output() - z.output()).abs() < 1e-14);
        }
        let mut f = LinearPlant::new_first_order_hold(&tf, t).unwrap();
        for n in 0..100 {
            let tn = n as f64 * t;
            assert!(
                (f.output() - (tn - 1.0 + (-tn).exp())).abs() < 1e-12,
                "n={n}"
            );
            f.step_ramped(tn, t);
        }
    }

    #[test]
    fn rejects_biproper() {
        assert!(LinearPlant::new(&Tf::s(&[1.0, 1.0], &[1.0, 2.0]), 0.01).is_none());
    }
}
