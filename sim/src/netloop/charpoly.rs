//! Closed-loop characteristic polynomials of the two-user loop, from the same
//! discrete-time blocks the per-tick code implements.
//!
//! With `G_i(z) = (z−1)^{s_i} n_i(z)/d_i(z)` the ZOH velocity/force plant of user i
//! (s_i = 1 when `G_i(s)` has a zero at s = 0, as all chapter-2 velocity TFs do),
//! `h_i(z) = (be_i + T Ke_i) z − be_i` the coupling numerator (4-39),
//! `H3 = T(z+1)/(2(z−1))` (4-41), `VE = ven/ved` (spring: k/1; spring-damper (4-65):
//! ((Tk+b)z − b)/(Tz)), and delays d21 (X₂ seen by user 1) and d12, the whole loop is
//! a single scalar loop through `C_1` (because `C_2 = −C_1`):
//!
//! `1 + Ks·VE·H3·(A_1 G_1 + A_2 G_2) = 0`, with
//! `A_1 = (h_1 z^{d12} + h_2)/(z^{d12}(z−1))`, `A_2 = (h_1 + h_2 z^{d21})/(z^{d21}(z−1))`.
//!
//! Clearing denominators and cancelling the structural `(z−1)^s`, s = min(s_1, s_2):
//!
//! `P(z) = 2 ved (z−1)^{2−s} z^{D} d_1 d_2 + Ks T ven (z+1) W(z)`, D = d12 + d21,
//! `W = [(h_1 z^{d12} + h_2) z^{d21} (z−1)^{s_1} n_1 d_2 + (h_1 + h_2 z^{d21}) z^{d12} (z−1)^{s_2} n_2 d_1] / (z−1)^s`.
//!
//! In the symmetric case this factors as `d(z)·z^d·P_sym(z)` with
//! `P_sym = 2 ved (z−1)^{2−s} z^d d + 2 Ks T ven (z+1)(z^d + 1) n h`,
//! which for the thesis x plant, T = 0.01, d = 1 is (4-51) (spring) and T·(4-72)
//! (spring-damper). The factor `d(z)` is the common mode `X_1 + X_2`, which the VE
//! never sees; `z^d` are delay-line states.
//!
//! **Cancelled modes.** Two eigenvalues at exactly z = 1 of the full per-tick state
//! are not in `P`: (a) the sum `Y_1 + Y_2` of the coupling integrators, which `C`
//! never sees; (b) the plant zero at z = 1 cancels a VE/coupling integrator — the
//! mode "VE holds a constant force while the device rests deflected", unreachable
//! from rest (the integrated velocity always equals the device displacement).
//! Both are bounded and do not affect the response to R from rest; see
//! [`super::state_matrix`] for the eigenvalue cross-check.
//!
//! **Uplink and downlink delays** (issue #14). With `u_i` ticks from user i to the
//! server and `w_i` back, the server's force is `C^s = VE·H3·(z^{−u_1} Y_1 − z^{−u_2} Y_2)`
//! and user i applies `z^{−w_i} C^s` (with the sign of user i). Following the loop
//! through `C^s` instead of `C_1` gives the same scalar loop with
//! `A_1 = (h_1 z^{−p11} + h_2 z^{−p12})/(z−1)`, `A_2 = (h_1 z^{−p21} + h_2 z^{−p22})/(z−1)`,
//! `p11 = w_1 + u_1`, `p12 = w_1 + u_2 + d12`, `p21 = w_2 + u_1 + d21`, `p22 = w_2 + u_2`,
//! where d21, d12 are the cross paths [`LoopConfig::cross_delays`]
//! (`d21 = d + u_2 + w_1`). With `Q_i = A_i (z−1) z^{M_i}`, `M_i = max(p_i1, p_i2)`:
//! `P = 2 ved (z−1)^{2−s} z^{M_1+M_2} d_1 d_2 + Ks T ven (z+1)[Q_1 z^{M_2} (z−1)^{s_1−s} n_1 d_2 + Q_2 z^{M_1} (z−1)^{s_2−s} n_2 d_1]`,
//! which is the polynomial above when u = w = 0. Symmetric (u_1 = u_2 = u,
//! w_1 = w_2 = w): `P_sym = 2 ved (z−1)^{2−s} z^{d'+u+w} d + 2 Ks T ven (z+1)(z^{d'} + 1) n h`
//! with `d' = d + u + w`.

use super::config::LoopConfig;
use crate::lti::{c2d_zoh_factored, FactoredZoh, Poly};
use crate::plant::{Axis, PlantSpec};

/// Why a polynomial could not be formed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CharPolyError {
    /// The plant is not strictly proper (no ZOH loop without an algebraic loop).
    #[error("plant {0} is not strictly proper")]
    Plant(String),
}

/// The ZOH plant of a spec on an axis, with its structural (z−1) factor kept.
pub fn discrete_plant(
    spec: &PlantSpec,
    axis: Axis,
    period_s: f64,
) -> Result<FactoredZoh, CharPolyError> {
    c2d_zoh_factored(&spec.velocity_tf_on(axis), period_s)
        .ok_or_else(|| CharPolyError::Plant(spec.name()))
}

fn zm1() -> Poly {
    Poly::linear_root(1.0)
}

fn ve_polys(cfg: &LoopConfig) -> (Poly, Poly) {
    let t = cfg.period_s;
    if cfg.ve.b == 0.0 {
        (Poly::constant(cfg.ve.k), Poly::constant(1.0))
    } else {
        (
            Poly::new(vec![-cfg.ve.b, t * cfg.ve.k + cfg.ve.b]),
            Poly::new(vec![0.0, t]),
        )
    }
}

fn coupling_num(cfg: &LoopConfig, i: usize) -> Poly {
    let c = cfg.couplings[i];
    Poly::new(vec![-c.be, c.be + cfg.period_s * c.ke])
}

/// Normalises a polynomial to leading coefficient 2 (the thesis's normalisation).
pub fn normalise_thesis(p: &Poly) -> Poly {
    p.scale(2.0 / p.leading())
}

/// The general closed-loop polynomial `P(z)` (see module docs), normalised to
/// leading coefficient 2. Valid for any plants, couplings and delays.
pub fn char_poly_general(cfg: &LoopConfig, axis: Axis) -> Result<Poly, CharPolyError> {
    Ok(normalise_thesis(&char_poly_general_raw(cfg, axis)?))
}

/// [`char_poly_general`] before normalisation: affine in the couplings' (Ke, be),
/// which is what the region maps exploit.
pub fn char_poly_general_raw(cfg: &LoopConfig, axis: Axis) -> Result<Poly, CharPolyError> {
    let t = cfg.period_s;
    let g1 = discrete_plant(&cfg.plants[0], axis, t)?;
    let g2 = discrete_plant(&cfg.plants[1], axis, t)?;
    let (ven, ved) = ve_polys(cfg);
    let h1 = coupling_num(cfg, 0);
    let h2 = coupling_num(cfg, 1);
    let [d21, d12] = cfg.cross_delays();
    let [u1, u2] = cfg.uplink;
    let [w1, w2] = cfg.downlink;
    // A_1 = (h_1 z^{−p11} + h_2 z^{−p12})/(z−1), A_2 = (h_1 z^{−p21} + h_2 z^{−p22})/(z−1)
    // (module docs); Q_i = A_i (z−1) z^{M_i}, M_i the larger exponent.
    let (p11, p12) = (w1 + u1, w1 + u2 + d12);
    let (p21, p22) = (w2 + u1 + d21, w2 + u2);
    let (m1, m2) = (p11.max(p12), p21.max(p22));
    let q1 = h1.shift(m1 - p11).add(&h2.shift(m1 - p12));
    let q2 = h1.shift(m2 - p21).add(&h2.shift(m2 - p22));
    let s = g1.z_minus_1.min(g2.z_minus_1);
    let term1 = q1
        .shift(m2)
        .mul(&zm1().pow(g1.z_minus_1 - s))
        .mul(&g1.num)
        .mul(&g2.den);
    let term2 = q2
        .shift(m1)
        .mul(&zm1().pow(g2.z_minus_1 - s))
        .mul(&g2.num)
        .mul(&g1.den);
    let w = term1.add(&term2);
    let left = ved
        .scale(2.0)
        .mul(&zm1().pow(2 - s))
        .shift(m1 + m2)
        .mul(&g1.den)
        .mul(&g2.den);
    let right = ven.scale(cfg.ks * t).mul(&Poly::linear_root(-1.0)).mul(&w);
    Ok(left.add(&right))
}

/// The reduced symmetric polynomial `P_sym(z)` (thesis form, leading coefficient 2),
/// using user 1's plant, coupling and delay. For the thesis x plant, T = 0.01, d = 1,
/// spring VE it is (4-51); for the spring-damper VE it is (4-72)'s `G_1/T`.
pub fn char_poly_symmetric(cfg: &LoopConfig, axis: Axis) -> Result<Poly, CharPolyError> {
    Ok(normalise_thesis(&char_poly_symmetric_raw(cfg, axis)?))
}

/// [`char_poly_symmetric`] before normalisation (affine in (Ke, be)).
pub fn char_poly_symmetric_raw(cfg: &LoopConfig, axis: Axis) -> Result<Poly, CharPolyError> {
    let t = cfg.period_s;
    let g = discrete_plant(&cfg.plants[0], axis, t)?;
    let (ven, ved) = ve_polys(cfg);
    let h = coupling_num(cfg, 0);
    let d = cfg.cross_delays()[0];
    // Force-path delay u + w (the same for both users in the symmetric case).
    let f = cfg.uplink[0] + cfg.downlink[0];
    let s = g.z_minus_1;
    let left = ved
        .scale(2.0)
        .mul(&zm1().pow(2 - s))
        .shift(d + f)
        .mul(&g.den);
    let zd1 = Poly::monomial(d).add(&Poly::constant(1.0));
    let right = ven
        .scale(2.0 * cfg.ks * t)
        .mul(&Poly::linear_root(-1.0))
        .mul(&zd1)
        .mul(&g.num)
        .mul(&h);
    Ok(left.add(&right))
}

/// The polynomial the predictions use: the reduced symmetric one when the loop is
/// symmetric (thesis form), the general one otherwise.
pub fn char_poly(cfg: &LoopConfig, axis: Axis) -> Result<Poly, CharPolyError> {
    Ok(normalise_thesis(&char_poly_raw(cfg, axis)?))
}

/// [`char_poly`] before normalisation.
pub fn char_poly_raw(cfg: &LoopConfig, axis: Axis) -> Result<Poly, CharPolyError> {
    if cfg.is_symmetric() {
        char_poly_symmetric_raw(cfg, axis)
    } else {
        char_poly_general_raw(cfg, axis)
    }
}

/// Steady-state `C_1` for step human forces `r1`, `r2` (N), assuming a stable loop
/// with Ke > 0: force balance through the plants' static gains,
/// `C1ss = (g_1 r_1 − g_2 r_2)/(g_1 + g_2)`, with `g_i` the plants' reduced gains at
/// z = 1 (for the thesis, r = ±1 N gives C1ss = 1 N, (4-56)). None if undefined.
pub fn steady_state_c1(cfg: &LoopConfig, axis: Axis, r1: f64, r2: f64) -> Option<f64> {
    let t = cfg.period_s;
    if cfg.couplings.iter().any(|c| c.ke == 0.0) {
        return None;
    }
    let g1 = discrete_plant(&cfg.plants[0], axis, t).ok()?;
    let g2 = discrete_plant(&cfg.plants[1], axis, t).ok()?;
    match g1.z_minus_1.cmp(&g2.z_minus_1) {
        std::cmp::Ordering::Greater => Some(-r2),
        std::cmp::Ordering::Less => Some(r1),
        std::cmp::Ordering::Equal => {
            let a = g1.num.eval(1.0) / g1.den.eval(1.0);
            let b = g2.num.eval(1.0) / g2.den.eval(1.0);
            let s = a + b;
            (s != 0.0 && s.is_finite()).then(|| (a * r1 - b * r2) / s)
        }
    }
}
