//! The server's per-tick steps 4 and 5: the VE integrator (4-41) and the VE force
//! (spring, or spring-damper (4-65)). Pure functions over explicit state.

use super::config::Ve;

/// State of the shared VE: the previous integrator output and input, per axis.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VeState {
    /// `V_1[n−1]` per axis (the VE's deflection state).
    pub v_prev: [f64; 3],
    /// `e[n−1] = Y_1[n−1] − Y_2[n−1]` per axis, N.
    pub e_prev: [f64; 3],
}

/// Steps 4 and 5 at one tick, per axis:
/// `e[n] = Y_1[n] − Y_2[n]`, `V_1[n] = V_1[n−1] + T/2·(e[n] + e[n−1])` (4-41),
/// `C_1[n] = k·V_1[n] + b·(V_1[n] − V_1[n−1])/T` (4-65; b = 0 gives the spring),
/// `C_2[n] = −C_1[n]`. Returns `(C_1[n], C_2[n], V_1[n])`.
#[inline(always)]
pub fn ve_step(
    state: &mut VeState,
    ve: &Ve,
    period_s: f64,
    y1: [f64; 3],
    y2: [f64; 3],
) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let mut c1 = [0.0; 3];
    let mut c2 = [0.0; 3];
    let mut v = [0.0; 3];
    for a in 0..3 {
        let e = y1[a] - y2[a];
        v[a] = state.v_prev[a] + period_s / 2.0 * (e + state.e_prev[a]);
        c1[a] = ve.k * v[a] + ve.b * (v[a] - state.v_prev[a]) / period_s;
        c2[a] = -c1[a];
        state.e_prev[a] = e;
    }
    state.v_prev = v;
    (c1, c2, v)
}

/// A VE tick at which the VE is held (a user is silent, real time): the state does
/// not change, `V_1[n] = V_1[n−1]`, and the force is the spring's alone,
/// `C_1[n] = k·V_1[n]` (the damper sees no motion), `C_2[n] = −C_1[n]`. The VE does
/// not integrate the live user's `Y` against a partner whose data has stopped: a
/// 300 ms client stall otherwise drove the VE to 1.3–7.7 m/s and `C_1` to 13–77 N
/// (`docs/security.md`). Returns `(C_1[n], C_2[n], V_1[n])`.
#[inline(always)]
pub fn ve_hold(state: &VeState, ve: &Ve) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let v = state.v_prev;
    let c1 = v.map(|va| ve.k * va);
    (c1, c1.map(|c| -c), v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoidal_integrator_of_constant() {
        // e = 1 from tick 0: V = T/2, 3T/2, 5T/2, ...
        let mut s = VeState::default();
        let ve = Ve { k: 2.0, b: 0.0 };
        for n in 0..10 {
            let (c1, c2, v) = ve_step(&mut s, &ve, 0.01, [1.0, 0.0, 0.0], [0.0; 3]);
            let expect = 0.01 * (n as f64 + 0.5);
            assert!((v[0] - expect).abs() < 1e-14);
            assert_eq!(c1[0], 2.0 * v[0]);
            assert_eq!(c2[0], -c1[0]);
        }
    }

    #[test]
    fn a_held_ve_keeps_its_state_and_renders_the_spring() {
        let mut s = VeState::default();
        let ve = Ve { k: 10.0, b: 3.0 };
        for _ in 0..5 {
            ve_step(&mut s, &ve, 0.01, [2.0, 0.0, 0.0], [0.5, 0.0, 0.0]);
        }
        let before = s;
        let (c1, c2, v) = ve_hold(&s, &ve);
        assert_eq!(s, before);
        assert_eq!(v, before.v_prev);
        assert_eq!(c1[0], 10.0 * v[0]);
        assert_eq!(c2[0], -c1[0]);
        // A held tick then a step: the integrator resumes from the held state.
        let (_, _, v2) = ve_step(&mut s, &ve, 0.01, [2.0, 0.0, 0.0], [0.5, 0.0, 0.0]);
        assert!(v2[0] > v[0]);
    }

    #[test]
    fn damper_term() {
        let mut s = VeState::default();
        let ve = Ve { k: 0.0, b: 3.0 };
        let (c1, _, v) = ve_step(&mut s, &ve, 0.01, [1.0, 0.0, 0.0], [0.0; 3]);
        assert!((c1[0] - 3.0 * v[0] / 0.01).abs() < 1e-12);
    }
}
