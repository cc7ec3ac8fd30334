//! Characteristic polynomials as the thesis prints them, for golden tests and for
//! `hapticnet reproduce` (transcribed, not derived), and (4-58)'s continuous-ramp
//! response.

/// (4-51), spring VE, thesis x plant, T = 0.01 s, d = 1: descending coefficients
/// with leading coefficient 2, for coupling `ke` (N/m), `be` (N·s/m), VE spring `k`
/// (N/m) and plant gain `ks`.
pub fn eq_4_51(ke: f64, be: f64, k: f64, ks: f64) -> [f64; 5] {
    let g = ks * k;
    [
        2.0,
        0.000014050968 * g * ke - 4.0766686 + 0.0014050968 * g * be,
        0.0014050968 * g * be + 2.1723384 + 0.000028101936 * g * ke,
        -0.095669777 - 0.0014050968 * g * be + 0.000014050968 * g * ke,
        -0.0014050968 * g * be,
    ]
}

/// (4-58), `C_1(z) = N_1(z)/D_1(z)` for the continuous unit ramps `R_1 = 1/s²`,
/// `R_2 = −1/s²` at k = 1, Ks = 1, T = 0.01 s: `N_1`'s descending coefficients
/// (degree 5, `N_1 = 10⁻²·z·[…]`), for coupling `ke` (N/m) and `be` (N·s/m), **as
/// printed**. `D_1` is (4-51)'s quartic times `(z − 1)²`. Two of the printed
/// coefficients carry an exponent typo ([`eq_4_58_num_corrected`]).
pub fn eq_4_58_num(ke: f64, be: f64) -> [f64; 6] {
    [
        1e-2 * 1.015978e-2 * (be + 1e-2 * ke),
        1e-2 * 1e-2 * (1.4082159 * be + 0.24241939e-2 * ke),
        1e-2 * 1e-3 * (-0.62374014 * be + 1.8004537e-2 * ke),
        1e-2 * 1e-3 * (-1.4082159 * be + 0.39223786e-2 * ke),
        1e-2 * -0.39223786e-3 * be,
        0.0,
    ]
}

/// [`eq_4_58_num`] with its two exponent typos corrected, as the continuous-ramp loop
/// gives them (`sim/tests/continuous_ramp.rs`): the z⁵ factor is `1.015978·10⁻³`
/// (printed `10⁻²`), and the be term of z⁴ is `0.14082159·be` (printed `1.4082159`;
/// the same 1.4082159 of the z² term is right). Every other printed digit agrees.
pub fn eq_4_58_num_corrected(ke: f64, be: f64) -> [f64; 6] {
    let mut n = eq_4_58_num(ke, be);
    n[0] = 1e-2 * 1.015978e-3 * (be + 1e-2 * ke);
    n[1] = 1e-2 * 1e-2 * (0.14082159 * be + 0.24241939e-2 * ke);
    n
}

/// (4-58)'s printed quartic factor of `D_1` (the z⁴..z⁰ of (4-51) at k = Ks = 1,
/// with its z constant printed −0.095669778).
pub fn eq_4_58_den_quartic(ke: f64, be: f64) -> [f64; 5] {
    [
        2.0,
        -4.0766686 + 0.14050968e-2 * be + 0.14050968e-4 * ke,
        2.1723384 + 0.14050968e-2 * be + 0.28101936e-4 * ke,
        -0.14050968e-2 * be + 0.14050968e-4 * ke - 0.095669778,
        -0.14050968e-2 * be,
    ]
}

/// (4-61)'s `DC(∞) = (1/T)·lim_{z→1} (z − 1)²/z²·C_1(z)` of the printed (4-58) with
/// its typos corrected: `N_1(1)/(T·quartic(1))`, T = 0.01 s. `C_1`'s slope per unit
/// slope of the ramp; the printed quartic's constants sum to a rounding residue of
/// 2.2e-8 (exactly 0 unrounded), so the value carries that relative error against
/// `5.62e-5·Ke`.
pub fn eq_4_58_dc(ke: f64, be: f64) -> f64 {
    let n: f64 = eq_4_58_num_corrected(ke, be).iter().sum();
    let d: f64 = eq_4_58_den_quartic(ke, be).iter().sum();
    n / (0.01 * d)
}
