//! Characteristic polynomials as the thesis prints them, for golden tests and for
//! `hapticnet reproduce` (transcribed, not derived).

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
