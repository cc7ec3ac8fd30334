//! The time-domain passivity approach on the raw cross path (Hannaford & Ryu 2002;
//! Ryu, Kwon & Hannaford 2004; the time-delay power network of Artigas et al.
//! 2010-2011), at each user's device port.
//!
//! The port of user i is `(C_i, X_i)`: the force the loop applies against the device
//! and the device velocity, with the power into the rest of the loop
//! `P_i[n] = C_i[n]·X_i[n]` (summed over the axes; the sign of the passivity observer
//! `po_energy_j`). Each side keeps
//! `E_in,i(n) = T·Σ_{k≤n} max(P_i[k], 0)` and `E_out,i(n) = T·Σ_{k≤n} max(−P_i[k], 0)`,
//! sends `E_in,i` with its velocity, and observes the flow from the other side:
//! `W_i(n) = E_in,j(s − 1) − E_out,i(n)`, `s` the tick of the remote velocity it uses
//! (`E_in,j(s − 1)` is what user j had when it sent `X_j[s]`; in the nominal loop
//! `s = n − d`). When the tentative `W_i(n) < 0` the passivity controller, a variable
//! damper in parallel at the impedance port, adds `α·X_i` to the force with
//! `α = −W/(T·|X_i|²)` (the energy it dissipates this tick is exactly the deficit),
//! bounded by `α_max` and not acting while `|X_i| < V_GUARD_M_S` (dividing by
//! `|X|² → 0` is the published slip this guard avoids). The energies are kept from the
//! force actually applied, so the observer after control is `W_i(n) ≥ 0` unless the
//! bound or the guard held `α` back.

/// Below this device speed (m/s, the norm over the axes) the controller does not act:
/// `α = −W/(T·|X|²)` would be unbounded.
pub const V_GUARD_M_S: f64 = 1e-6;

/// One side's energies, J.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TdpaPort {
    /// `E_in,i`, J: energy that entered the loop at this port (after control).
    pub e_in_j: f64,
    /// `E_out,i`, J: energy that left the loop at this port (after control).
    pub e_out_j: f64,
}

/// What the controller did at one tick.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TdpaTick {
    /// The force applied against the device, `C_i + α·X_i`, N.
    pub force_n: [f64; 3],
    /// The controller's damper α, N·s/m (0 when inactive).
    pub alpha_ns_per_m: f64,
    /// The observer after control, `W_i(n) = E_in,j(s − 1) − E_out,i(n)`, J.
    pub observer_j: f64,
}

#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// One tick at user i's port: `e_in_remote` is the other side's `E_in` that arrived
/// with the remote velocity used (J), `c` the VE force (N), `x` the device velocity
/// (m/s). Updates the port's energies.
#[inline(always)]
pub fn tdpa_step(
    port: &mut TdpaPort,
    period_s: f64,
    alpha_max_ns_per_m: f64,
    e_in_remote: f64,
    c: [f64; 3],
    x: [f64; 3],
) -> TdpaTick {
    let p = dot(c, x);
    let w = e_in_remote - port.e_out_j - period_s * (-p).max(0.0);
    let v2 = dot(x, x);
    let alpha = if w < 0.0 && v2 > V_GUARD_M_S * V_GUARD_M_S {
        (-w / (period_s * v2)).min(alpha_max_ns_per_m)
    } else {
        0.0
    };
    let force_n = if alpha > 0.0 {
        [
            c[0] + alpha * x[0],
            c[1] + alpha * x[1],
            c[2] + alpha * x[2],
        ]
    } else {
        c
    };
    let p = dot(force_n, x);
    port.e_in_j += period_s * p.max(0.0);
    port.e_out_j += period_s * (-p).max(0.0);
    TdpaTick {
        force_n,
        alpha_ns_per_m: alpha,
        observer_j: e_in_remote - port.e_out_j,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_controller_dissipates_exactly_the_deficit() {
        let t = 0.001;
        let mut port = TdpaPort {
            e_in_j: 0.0,
            e_out_j: 0.010,
        };
        // The loop would deliver 0.5 N·0.2 m/s = 0.1 W into the device with only
        // 0.0100 J received: W = 0.0100 − 0.0100 − 0.0001 < 0.
        let r = tdpa_step(&mut port, t, 1e6, 0.010, [-0.5, 0.0, 0.0], [0.2, 0.0, 0.0]);
        assert!(r.alpha_ns_per_m > 0.0);
        assert!(r.observer_j.abs() < 1e-15, "{}", r.observer_j);
        assert!((r.alpha_ns_per_m - 0.0001 / (t * 0.04)).abs() < 1e-9);
        // Bounded: with a small bound the deficit is not all dissipated.
        let mut port = TdpaPort {
            e_in_j: 0.0,
            e_out_j: 0.010,
        };
        let r = tdpa_step(&mut port, t, 1.0, 0.010, [-0.5, 0.0, 0.0], [0.2, 0.0, 0.0]);
        assert_eq!(r.alpha_ns_per_m, 1.0);
        assert!(r.observer_j < 0.0);
    }

    #[test]
    fn no_action_with_enough_energy_or_at_rest() {
        let mut port = TdpaPort::default();
        let r = tdpa_step(
            &mut port,
            0.001,
            100.0,
            1.0,
            [-0.5, 0.0, 0.0],
            [0.2, 0.0, 0.0],
        );
        assert_eq!(r.alpha_ns_per_m, 0.0);
        assert_eq!(r.force_n, [-0.5, 0.0, 0.0]);
        // A deficit at v ≈ 0: the guard holds (no division by |X|² → 0).
        let mut port = TdpaPort {
            e_in_j: 0.0,
            e_out_j: 1.0,
        };
        let r = tdpa_step(
            &mut port,
            0.001,
            100.0,
            0.0,
            [-0.5, 0.0, 0.0],
            [1e-9, 0.0, 0.0],
        );
        assert_eq!(r.alpha_ns_per_m, 0.0);
        assert!(r.alpha_ns_per_m.is_finite() && r.observer_j.is_finite());
    }
}
