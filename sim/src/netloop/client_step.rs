//! The client's per-tick steps 1, 2, 3 and 6 (plant sample, cross path, virtual
//! coupling, held force into the plant). Pure functions over explicit state: the
//! offline simulator and the networked client call exactly these.

use super::config::Coupling;

pub use super::record::FLAG_CLAMPED;

/// State of one user's virtual coupling (4-39): the previous output and input.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CouplingState {
    /// `Y_i[n−1]` per axis, N.
    pub y_prev: [f64; 3],
    /// `O_i[n−1]` per axis, m/s.
    pub o_prev: [f64; 3],
}

/// Steps 2 and 3 for one user at one tick:
/// `O_i[n] = X_i[n] − X_j[n−d]` and
/// `Y_i[n] = Y_i[n−1] + (be + T·Ke)·O_i[n] − be·O_i[n−1]` (4-39), per axis.
/// Returns `(O_i[n], Y_i[n])`.
#[inline(always)]
pub fn coupling_step(
    state: &mut CouplingState,
    coupling: &Coupling,
    period_s: f64,
    x_i: [f64; 3],
    x_j_delayed: [f64; 3],
) -> ([f64; 3], [f64; 3]) {
    let mut o = [0.0; 3];
    let mut y = [0.0; 3];
    let g = coupling.be + period_s * coupling.ke;
    for a in 0..3 {
        o[a] = x_i[a] - x_j_delayed[a];
        y[a] = state.y_prev[a] + g * o[a] - coupling.be * state.o_prev[a];
    }
    state.y_prev = y;
    state.o_prev = o;
    (o, y)
}

/// Step 6's input: the force commanded on the plant over the tick,
/// `Ks·(R_i[n] − C_i[n])` per axis, inactive axes 0. The clamp at the device's
/// limit is the device's safety wrapper's ([`crate::device::SafeDevice`]).
#[inline(always)]
pub fn plant_force(ks: f64, r: [f64; 3], c: [f64; 3], axes: [bool; 3]) -> [f64; 3] {
    // One axis at a time with constant indices, so the array stays in registers.
    let axis = |a: usize| -> f64 {
        if !axes[a] {
            return 0.0;
        }
        ks * (r[a] - c[a])
    };
    [axis(0), axis(1), axis(2)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coupling_matches_transfer_function_4_39() {
        // Impulse response of ((be+T Ke) z − be)/(z − 1): be+T·Ke, then T·Ke forever.
        let c = Coupling { ke: 100.0, be: 2.0 };
        let t = 0.01;
        let mut s = CouplingState::default();
        let (_, y0) = coupling_step(&mut s, &c, t, [1.0, 0.0, 0.0], [0.0; 3]);
        assert!((y0[0] - 3.0).abs() < 1e-15);
        for _ in 0..5 {
            let (_, y) = coupling_step(&mut s, &c, t, [0.0; 3], [0.0; 3]);
            assert!((y[0] - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn the_command_is_ks_times_r_minus_c_on_active_axes_only() {
        let f = plant_force(2.0, [20.0, 1.0, 1.0], [0.5, 0.0, 0.0], [true, false, true]);
        assert_eq!(f, [39.0, 0.0, 2.0], "no clamp here: the wrapper clamps");
    }
}
