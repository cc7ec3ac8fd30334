//! Discretization of continuous-time models: exact zero-order hold (matrix
//! exponential), exact first-order (ramp-invariant) hold, backward rectangular `s → (z−1)/(Tz)` (thesis 3-15, 3-26) and Tustin.

use super::poly::Poly;
use super::ss::Ss;
use super::tf::{Domain, Tf};
use nalgebra::{DMatrix, DVector};

/// The exact ZOH discretization of a state-space model: `Φ = e^{AT}`, `Γ = ∫₀ᵀ e^{Aτ}dτ B`.
#[derive(Debug, Clone, PartialEq)]
pub struct ZohSs {
    /// `Φ = e^{AT}`.
    pub phi: DMatrix<f64>,
    /// `Γ = ∫₀ᵀ e^{Aτ} dτ · B`.
    pub gamma: DVector<f64>,
    /// Output row (unchanged by ZOH).
    pub c: DVector<f64>,
    /// Feed-through (unchanged by ZOH).
    pub d: f64,
}

/// ZOH-discretizes `ss` with period `t_s` using the augmented matrix exponential
/// `exp([[A, B], [0, 0]]·T) = [[Φ, Γ], [0, 1]]`.
pub fn zoh_ss(ss: &Ss, t_s: f64) -> ZohSs {
    let n = ss.order();
    let mut m = DMatrix::<f64>::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&(&ss.a * t_s));
    for i in 0..n {
        m[(i, n)] = ss.b[i] * t_s;
    }
    let e = m.exp();
    let phi = e.view((0, 0), (n, n)).into_owned();
    let gamma = DVector::from_fn(n, |i, _| e[(i, n)]);
    ZohSs {
        phi,
        gamma,
        c: ss.c.clone(),
        d: ss.d,
    }
}

/// The exact discretization of a state-space model whose input varies linearly across
/// each period (first-order hold, ramp-invariant):
/// `x[n+1] = Φ x[n] + Γ0 u[n] + Γ1 (u[n+1] − u[n])`, exact when `u(t)` is the straight
/// line from `u[n]` at `nT` to `u[n+1]` at `(n+1)T`.
#[derive(Debug, Clone, PartialEq)]
pub struct FohSs {
    /// `Φ = e^{AT}`.
    pub phi: DMatrix<f64>,
    /// `Γ0 = ∫₀ᵀ e^{Aτ} dτ · B`, the held part (the ZOH `Γ`).
    pub gamma0: DVector<f64>,
    /// `Γ1 = ∫₀ᵀ e^{Aτ} B (T − τ)/T dτ`, the weight of the change across the period.
    pub gamma1: DVector<f64>,
    /// Output row (unchanged).
    pub c: DVector<f64>,
    /// Feed-through (unchanged).
    pub d: f64,
}

/// First-order-hold discretization of `ss` with period `t_s`, all three matrices from
/// one augmented matrix exponential:
/// `exp([[A T, B T, 0], [0, 0, 1], [0, 0, 0]]) = [[Φ, Γ0, Γ1], [0, 1, 1], [0, 0, 1]]`
/// (the state `(x, u, w)` with `ẋ = Ax + Bu`, `u̇ = w/T`, `ẇ = 0` run over one period:
/// from `u = 1, w = 0` it gives `Γ0`, from `u = 0, w = 1`, a ramp from 0 to 1, `Γ1`).
pub fn foh_ss(ss: &Ss, t_s: f64) -> FohSs {
    let n = ss.order();
    let mut m = DMatrix::<f64>::zeros(n + 2, n + 2);
    m.view_mut((0, 0), (n, n)).copy_from(&(&ss.a * t_s));
    for i in 0..n {
        m[(i, n)] = ss.b[i] * t_s;
    }
    m[(n, n + 1)] = 1.0;
    let e = m.exp();
    FohSs {
        phi: e.view((0, 0), (n, n)).into_owned(),
        gamma0: DVector::from_fn(n, |i, _| e[(i, n)]),
        gamma1: DVector::from_fn(n, |i, _| e[(i, n + 1)]),
        c: ss.c.clone(),
        d: ss.d,
    }
}

/// ZOH transfer function `G(z) = (1 − z⁻¹)·Z{G(s)/s}` of a proper `G(s)`.
pub fn c2d_zoh(tf: &Tf, t_s: f64) -> Option<Tf> {
    let ss = Ss::from_tf(tf)?;
    let z = zoh_ss(&ss, t_s);
    let d = Ss {
        a: z.phi,
        b: z.gamma,
        c: z.c,
        d: z.d,
    };
    Some(d.to_tf(Domain::Z { period_s: t_s }))
}

/// ZOH discretization that keeps a structural zero at `z = 1` exact.
///
/// If `G(s) = s·P(s)` (the constant numerator coefficient is exactly 0, as for every
/// velocity/force transfer function of chapter 2), then
/// `G(z) = (z − 1)·C_P adj(zI − Φ_P) B_P / det(zI − Φ_P)` with `Φ_P = e^{A_P T}`:
/// the sampled impulse response of `P` times `(1 − z⁻¹)·z`. The factor `(z − 1)` is
/// returned as a count, not multiplied in, so that the loop algebra can cancel it
/// exactly against an integrator pole (the cancellation that takes the thesis's
/// characteristic polynomial (4-51) to degree 4).
#[derive(Debug, Clone, PartialEq)]
pub struct FactoredZoh {
    /// Number of `(z − 1)` factors split off the numerator (0 or 1).
    pub z_minus_1: usize,
    /// Remaining numerator (ascending in `z`).
    pub num: Poly,
    /// Denominator (ascending in `z`, monic).
    pub den: Poly,
}

impl FactoredZoh {
    /// Full numerator `(z − 1)^m · num`.
    pub fn full_num(&self) -> Poly {
        Poly::linear_root(1.0).pow(self.z_minus_1).mul(&self.num)
    }

    /// As a transfer function in `z`.
    pub fn to_tf(&self, t_s: f64) -> Tf {
        Tf {
            num: self.full_num(),
            den: self.den.clone(),
            domain: Domain::Z { period_s: t_s },
        }
    }
}

/// See [`FactoredZoh`]. Requires a strictly proper `tf`.
pub fn c2d_zoh_factored(tf: &Tf, t_s: f64) -> Option<FactoredZoh> {
    if !tf.is_strictly_proper() {
        return None;
    }
    if let Some(p_num) = tf.num.strip_x_factor() {
        let p = Tf {
            num: p_num,
            den: tf.den.clone(),
            domain: Domain::S,
        };
        let ss = Ss::from_tf(&p)?;
        let phi = (&ss.a * t_s).exp();
        let sampled = Ss {
            a: phi,
            b: ss.b.clone(),
            c: ss.c.clone(),
            d: 0.0,
        };
        let g = sampled.to_tf(Domain::Z { period_s: t_s });
        Some(FactoredZoh {
            z_minus_1: 1,
            num: g.num,
            den: g.den,
        })
    } else {
        let g = c2d_zoh(tf, t_s)?;
        Some(FactoredZoh {
            z_minus_1: 0,
            num: g.num,
            den: g.den,
        })
    }
}

/// Substitutes `s = f(z) = a(z)/c(z)` into `N(s)/D(s)` and clears denominators.
fn substitute(tf: &Tf, a: &Poly, c: &Poly, t_s: f64) -> Tf {
    let n = tf.num.degree().max(tf.den.degree());
    let map = |p: &Poly| {
        let mut out = Poly::constant(0.0);
        for (i, &coef) in p.coeffs().iter().enumerate() {
            if coef != 0.0 {
                out = out.add(&a.pow(i).mul(&c.pow(n - i)).scale(coef));
            }
        }
        out
    };
    Tf {
        num: map(&tf.num),
        den: map(&tf.den),
        domain: Domain::Z { period_s: t_s },
    }
}

/// Backward rectangular rule `s → (z − 1)/(T z)` (thesis 3-15, 3-26).
pub fn c2d_backward(tf: &Tf, t_s: f64) -> Tf {
    substitute(tf, &Poly::linear_root(1.0), &Poly::new(vec![0.0, t_s]), t_s)
}

/// Tustin (bilinear) rule `s → (2/T)(z − 1)/(z + 1)`.
pub fn c2d_tustin(tf: &Tf, t_s: f64) -> Tf {
    substitute(
        tf,
        &Poly::linear_root(1.0).scale(2.0 / t_s),
        &Poly::linear_root(-1.0),
        t_s,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zoh_first_order_analytic() {
        // a/(s+a) → (1−e^{−aT})/(z − e^{−aT})
        let a = 3.0;
        let t = 0.01;
        let g = c2d_zoh(&Tf::s(&[a], &[1.0, a]), t).unwrap();
        let p = (-a * t).exp();
        let g = g.monic();
        assert!((g.den.coeffs()[0] + p).abs() < 1e-14);
        assert!((g.num.coeffs()[0] - (1.0 - p)).abs() < 1e-14);
    }

    /// 1/(s + 1) under the continuous ramp u(t) = t: y(t) = t − 1 + e^{−t}. The FOH
    /// step reproduces it at every sample; the ZOH step (u held at nT) does not.
    #[test]
    fn foh_first_order_follows_the_analytic_ramp_response() {
        let ss = Ss::from_tf(&Tf::s(&[1.0], &[1.0, 1.0])).unwrap();
        for t in [0.001, 0.01, 0.1, 0.5] {
            let f = foh_ss(&ss, t);
            let z = zoh_ss(&ss, t);
            assert!((&f.phi - &z.phi).amax() < 1e-15 && (&f.gamma0 - &z.gamma).amax() < 1e-15);
            let (mut x, mut xz) = (DVector::zeros(1), DVector::zeros(1));
            let mut worst_zoh: f64 = 0.0;
            // 10 s: long enough for the held ramp's T/2 lag to build up.
            for n in 0..(10.0 / t) as usize {
                let tn = n as f64 * t;
                let exact = tn - 1.0 + (-tn).exp();
                let y = f.c.dot(&x);
                assert!((y - exact).abs() < 1e-12, "T={t} n={n}: {y} vs {exact}");
                worst_zoh = worst_zoh.max((f.c.dot(&xz) - exact).abs());
                let (u, u_next) = (tn, (n + 1) as f64 * t);
                x = &f.phi * &x + &f.gamma0 * u + &f.gamma1 * (u_next - u);
                xz = &z.phi * &xz + &z.gamma * u;
            }
            // The held ramp lags by about T/2 in steady state.
            assert!(worst_zoh > 0.4 * t, "T={t}: ZOH error {worst_zoh}");
        }
    }

    /// Γ1 against its closed form for an invertible A:
    /// `Γ1 = (A⁻²(Φ − I)/T − A⁻¹) B` (integrate `e^{Aτ}(T − τ)/T` by parts).
    #[test]
    fn foh_gamma1_matches_its_closed_form_on_the_thesis_plant() {
        let ss = Ss::from_tf(&Tf::s(&[22.53, 0.0], &[1.0, 304.0, 304.0])).unwrap();
        let t = 0.01;
        let f = foh_ss(&ss, t);
        let ai = ss.a.clone().try_inverse().unwrap();
        let id = DMatrix::<f64>::identity(2, 2);
        let closed = (&ai * &ai * (&f.phi - &id) / t - &ai) * &ss.b;
        let d = (&closed - &f.gamma1).amax() / closed.amax();
        assert!(d < 1e-10, "{d}");
    }

    #[test]
    fn factored_zoh_matches_plain_zoh() {
        let h = Tf::s(&[22.53, 0.0], &[1.0, 304.0, 304.0]);
        let f = c2d_zoh_factored(&h, 0.01).unwrap();
        assert_eq!(f.z_minus_1, 1);
        let plain = c2d_zoh(&h, 0.01).unwrap().monic();
        let fact = f.to_tf(0.01).monic();
        for w in [0.1, 1.0, 2.5] {
            let d = plain.freq_response(w) - fact.freq_response(w);
            assert!(d.norm() < 1e-12, "w={w}: {d}");
        }
    }

    #[test]
    fn backward_rectangular_first_order_matches_3_15() {
        // K/(m s + b) → T K z / ((m + b T) z − m)
        let (k, m, b, t) = (2.0, 0.5, 3.0, 0.01);
        let g = c2d_backward(&Tf::s(&[k], &[m, b]), t);
        // compare at a point
        let z = nalgebra::Complex::new(0.3, 0.7);
        let expect = (z * (t * k)) / (z * (m + b * t) - m);
        assert!((g.eval(z) - expect).norm() < 1e-12);
    }

    #[test]
    fn tustin_integrator() {
        // 1/s → T/2 (z+1)/(z−1)
        let g = c2d_tustin(&Tf::s(&[1.0], &[1.0, 0.0]), 0.01);
        let z = nalgebra::Complex::new(0.2, -0.4);
        let expect = (z + 1.0) * 0.005 / (z - 1.0);
        assert!((g.eval(z) - expect).norm() < 1e-12);
    }
}
