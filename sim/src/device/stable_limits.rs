//! The largest stiffness and damping a device renders stably at a tick rate: the two
//! ends of its Z-width, what HDAPI reports as `HD_NOMINAL_MAX_STIFFNESS` and
//! `HD_NOMINAL_MAX_DAMPING` and CHAI3D as `m_maxLinearStiffness` /
//! `m_maxLinearDamping`.
//!
//! For a simulated device they are computed, not looked up: the device's velocity/
//! force transfer function `P(s)`, ZOH-sampled at period T, drives the thesis's own
//! virtual coupling (4-39) `H(z) = ((B + T K) z − B)/(z − 1)` against a fixed point
//! (the one-port virtual wall, the other side of the coupling rigid), so the closed
//! loop's characteristic polynomial is `(z − 1)·den P_d(z) + ((B + T K) z − B)·num P_d(z)`.
//! The maximum stiffness is the largest K (at B = 0) and the maximum damping the
//! largest B (at K = 0) for which that polynomial passes the project's certified
//! stability rule ([`crate::stability::decide::verdict`]), found by bisection to
//! 0.1 % of the value.
//!
//! **Reading.** A vendor's figure (the PHANToM Premium 1.5's data sheet: 3.5 N/mm)
//! is a measured wall on the real hardware with its own servo; the value here is
//! the model's. The model's K limit is the one a control engineer would use for a
//! capability check: a coupling stiffer than the stiffest wall the device can hold
//! at that rate is not a coupling that device can render, whatever the rest of the
//! loop does. The two-user loop's own stability is still decided by `predict`.

use crate::lti::{c2d_zoh, Poly, Tf};
use crate::stability::decide::verdict;
use crate::stability::jury::Verdict;

/// Upper end of the search, N/m or N·s/m: a limit at or above this is reported as
/// this value (a model with no finite limit in range).
pub const SEARCH_CEILING: f64 = 1e9;

/// True when the velocity plant `p` (in s, m/s per N) sampled at `period_s` under
/// the wall coupling (K N/m, B N·s/m) is stable.
pub fn wall_is_stable(pd: &Tf, k_n_per_m: f64, b_n_s_per_m: f64, period_s: f64) -> bool {
    let zm1 = Poly::from_descending(&[1.0, -1.0]);
    let h_num = Poly::from_descending(&[b_n_s_per_m + period_s * k_n_per_m, -b_n_s_per_m]);
    let mut ch = zm1.mul(&pd.den).add(&h_num.mul(&pd.num));
    // Structural roots at z = 1 (the free position under a pure damper, the zero at
    // s = 0 of a position-servoed plant such as the PHANToM's (2-98)) are the same for
    // every gain and are no instability of the wall: they are divided out.
    while ch.degree() > 0 {
        let (q, rem) = ch.deflate(1.0);
        if rem.abs() > 1e-12 * ch.l1_norm() {
            break;
        }
        ch = q;
    }
    verdict(ch.coeffs()) == Verdict::Stable
}

/// The largest value of a gain in `(0, SEARCH_CEILING]` for which `stable(g)` holds,
/// assuming it holds on `(0, limit]` and fails above; to a relative 1e-3. Returns
/// 0 when even the smallest probe fails.
fn bisect(stable: impl Fn(f64) -> bool) -> f64 {
    let mut lo = 1e-6;
    if !stable(lo) {
        return 0.0;
    }
    let mut hi = lo;
    while stable(hi) {
        lo = hi;
        hi *= 4.0;
        if hi >= SEARCH_CEILING {
            if stable(SEARCH_CEILING) {
                return SEARCH_CEILING;
            }
            hi = SEARCH_CEILING;
            break;
        }
    }
    while hi - lo > 1e-3 * lo {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The stable wall limits of a velocity plant at a period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallLimits {
    /// Largest stable wall stiffness at zero wall damping, N/m.
    pub max_stiffness_n_per_m: f64,
    /// Largest stable wall damping at zero wall stiffness, N·s/m.
    pub max_damping_n_s_per_m: f64,
}

/// [`WallLimits`] of the velocity/force plant `p` (m/s per N, in s) at `period_s`.
/// None when `p` cannot be ZOH-sampled (not proper).
pub fn wall_limits(p: &Tf, period_s: f64) -> Option<WallLimits> {
    let pd = c2d_zoh(p, period_s)?;
    Some(WallLimits {
        max_stiffness_n_per_m: bisect(|k| wall_is_stable(&pd, k, 0.0, period_s)),
        max_damping_n_s_per_m: bisect(|b| wall_is_stable(&pd, 0.0, b, period_s)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `1/(s + 1)` sampled at T: `a = e^{−T}`, `P_d = (1 − a)/(z − a)`. The wall's
    /// polynomial `z² − (1 + a − T K (1 − a)) z + a` is stable iff
    /// `K < 2 (1 + a)/(T (1 − a))`; the damper's, `z − a + B (1 − a)`, iff
    /// `B < (1 + a)/(1 − a)`.
    #[test]
    fn a_first_order_plant_gives_its_closed_form_limits() {
        let t: f64 = 0.01;
        let a = (-t).exp();
        let k_max = 2.0 * (1.0 + a) / (t * (1.0 - a));
        let b_max = (1.0 + a) / (1.0 - a);
        let p = Tf::s(&[1.0], &[1.0, 1.0]);
        let l = wall_limits(&p, t).unwrap();
        assert!(
            (l.max_stiffness_n_per_m / k_max - 1.0).abs() < 2e-3,
            "{l:?} vs {k_max}"
        );
        assert!(
            (l.max_damping_n_s_per_m / b_max - 1.0).abs() < 2e-3,
            "{l:?} vs {b_max}"
        );
        let pd = c2d_zoh(&p, t).unwrap();
        assert!(wall_is_stable(&pd, 0.99 * k_max, 0.0, t));
        assert!(
            !wall_is_stable(&pd, 1.01 * k_max, 0.0, t),
            "above the bound"
        );
        assert!(
            !wall_is_stable(&pd, 0.0, 1.01 * b_max, t),
            "above the bound"
        );
    }
}
