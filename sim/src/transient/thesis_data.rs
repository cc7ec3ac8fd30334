//! The numbers printed in the thesis's Tables 4-1..4-5 and 5-1..5-5, transcribed
//! as printed (no corrections; `None` is the thesis's "-"). Times in Tables 5-x are
//! on the Simulink clock, whose step is at t = 1 s (see `docs/transient.md`).

/// One printed row of Tables 5-1..5-5.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrintedTransient {
    /// VE spring k, N/m.
    pub k: f64,
    /// VE damper b, N·s/m (0 for the spring tables 5-1, 5-2).
    pub b: f64,
    /// Coupling Ke, N/m, from the matching Table 4-x row.
    pub ke: f64,
    /// Coupling be, N·s/m, from the matching Table 4-x row.
    pub be: f64,
    /// e(∞), N (Tables 5-1, 5-2 only).
    pub e_inf: Option<f64>,
    /// Mp, N.
    pub mp: Option<f64>,
    /// tp, s (Simulink clock).
    pub tp: Option<f64>,
    /// ts(5 %), s (Simulink clock).
    pub ts5: Option<f64>,
    /// ts(2 %), s (Simulink clock).
    pub ts2: Option<f64>,
    /// t_d "duplicating time", s.
    pub td: Option<f64>,
    /// t_r, s (Simulink clock).
    pub tr: Option<f64>,
    /// t_delay, s (Simulink clock).
    pub tdelay: Option<f64>,
}

#[allow(clippy::too_many_arguments)]
const fn spring(
    k: f64,
    ke: f64,
    be: f64,
    mp: Option<f64>,
    tp: Option<f64>,
    ts5: f64,
    ts2: f64,
    td: f64,
    tr: f64,
    tdelay: f64,
) -> PrintedTransient {
    PrintedTransient {
        k,
        b: 0.0,
        ke,
        be,
        e_inf: Some(0.0),
        mp,
        tp,
        ts5: Some(ts5),
        ts2: Some(ts2),
        td: Some(td),
        tr: Some(tr),
        tdelay: Some(tdelay),
    }
}

#[allow(clippy::too_many_arguments)]
const fn damped(
    k: f64,
    b: f64,
    ke: f64,
    be: f64,
    mp: Option<f64>,
    tp: Option<f64>,
    ts5: Option<f64>,
    ts2: Option<f64>,
    td: Option<f64>,
    tr: f64,
    tdelay: f64,
) -> PrintedTransient {
    PrintedTransient {
        k,
        b,
        ke,
        be,
        e_inf: None,
        mp,
        tp,
        ts5,
        ts2,
        td,
        tr: Some(tr),
        tdelay: Some(tdelay),
    }
}

/// Table 5-1, k ≥ 1 (Ke, be from Table 4-1; k = 1 from the text of §4.5: Ke = 1,
/// be = 17).
#[rustfmt::skip]
pub const TABLE_5_1: [PrintedTransient; 10] = [
    spring(1.0, 1.0, 17.0, None, None, 23.5, 41.1, 79.08, 10.35, 1.01),
    spring(5.0, 1.0, 17.0, None, None, 1.0893, 11.26, 57.25, 1.07, 1.01),
    spring(10.0, 1.0, 17.0, Some(1.2132), Some(1.05), 1.115, 1.2089, 47.77, 1.04, 1.01),
    spring(15.0, 1.0, 17.0, Some(1.4689), Some(1.04), 1.1665, 1.2465, 41.47, 1.03, 1.01),
    spring(20.0, 1.0, 17.0, Some(1.6667), Some(1.04), 1.3451, 1.4885, 1.5, 1.02, 1.01),
    spring(25.0, 1.0, 17.0, Some(1.8293), Some(1.03), 2.8794, 3.6277, 1.61, 1.02, 1.01),
    spring(30.0, 1.0, 14.8, Some(1.9098), Some(1.25), 25.2648, 33.5072, 1.54, 1.02, 1.01),
    spring(35.0, 1.0, 12.7, Some(1.92), Some(1.28), 38.395, 36.8872, 2.43, 1.02, 1.01),
    spring(40.0, 1.0, 11.1, Some(1.9129), Some(1.28), 27.4148, 36.8872, 12.44, 1.02, 1.01),
    spring(43.0, 1.0, 10.3, Some(1.8946), Some(1.28), 16.4349, 21.3554, 7.01, 1.02, 1.01),
];

/// Table 5-2, k < 1 (Ke, be from Table 4-2).
#[rustfmt::skip]
pub const TABLE_5_2: [PrintedTransient; 6] = [
    spring(0.5, 1.0, 17.0, None, None, 39.95, 58.94, 95.15, 24.55, 1.01),
    spring(0.1, 18.0, 17.3, None, None, 6.48, 8.03, 11.56, 5.26, 1.01),
    spring(0.05, 1.0, 17.0, None, None, 219.04, 274.56, 349.31, 169.17, 1.02),
    spring(0.01, 176.0, 19.9, Some(1.0355), Some(1.3478), 5.0888, 9.11, 5.71, 4.67, 1.03),
    spring(0.005, 401.0, 23.8, Some(1.0599), Some(1.4375), 7.3, 8.77, 4.95, 4.24, 1.04),
    spring(0.001, 1224.0, 14.3, Some(1.0097), Some(1.580), 6.9156, 7.64, 8.49, 6.15, 1.08),
];

/// Table 5-3, case I, k = 0.05 N/m (Ke, be from Table 4-3).
#[rustfmt::skip]
pub const TABLE_5_3: [PrintedTransient; 3] = [
    damped(0.05, 0.05, 31.0, 8.9, None, None, Some(7.99), Some(10.08), Some(14.58), 6.34, 1.01),
    damped(0.05, 1.0, 24.0, 6.6, Some(1.2806), Some(1.31), Some(20.7), Some(40.68), Some(90.95), 1.02, 1.01),
    damped(0.05, 30.0, 13.0, 0.1, Some(1.8195), Some(1.17), Some(14.32), Some(19.87), Some(7.26), 1.02, 1.01),
];

/// Table 5-4, case II, k = 1 N/m (Ke, be from Table 4-4).
#[rustfmt::skip]
pub const TABLE_5_4: [PrintedTransient; 3] = [
    damped(1.0, 0.05, 2.0, 14.0, None, None, Some(11.61), Some(18.82), Some(34.55), 5.92, 1.01),
    damped(1.0, 1.0, 2.0, 6.8, Some(1.2423), Some(1.02), Some(11.478), Some(15.25), Some(2.36), 1.02, 1.01),
    damped(1.0, 30.0, 2.0, 0.2, Some(1.2591), Some(1.15), Some(3.0183), Some(30.56), Some(109.56), 1.02, 1.01),
];

/// Table 5-5, case III, k = 30 N/m (Ke, be from Table 4-5).
#[rustfmt::skip]
pub const TABLE_5_5: [PrintedTransient; 3] = [
    damped(30.0, 0.05, 0.0, 15.3, Some(1.9394), Some(1.03), Some(19.0352), Some(26.6762), Some(7.91), 1.02, 1.01),
    damped(30.0, 1.0, 0.0, 5.5, Some(1.6078), Some(1.11), Some(7.5683), Some(12.5), Some(1.95), 1.02, 1.01),
    damped(30.0, 30.0, 0.0, 0.2, Some(1.117), Some(1.02), None, None, None, 1.02, 1.01),
];

/// A printed ramp-error coefficient `k_v = (a·Ke + b·be + c)/(d·Ke + e·be + f)`
/// (any printed overall factor multiplied into the numerator).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrintedKv {
    /// The formula as printed.
    pub text: &'static str,
    /// Numerator coefficients of Ke, be and 1.
    pub num: [f64; 3],
    /// Denominator coefficients of Ke, be and 1.
    pub den: [f64; 3],
}

impl PrintedKv {
    /// The printed formula evaluated at (Ke, be); None if its denominator is 0.
    pub fn eval(&self, ke: f64, be: f64) -> Option<f64> {
        let n = self.num[0] * ke + self.num[1] * be + self.num[2];
        let d = self.den[0] * ke + self.den[1] * be + self.den[2];
        (d != 0.0).then(|| n / d)
    }
}

/// One printed row of Tables 4-1..4-5 (and the k = 1 result of §4.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrintedSteadyState {
    /// VE spring k, N/m.
    pub k: f64,
    /// VE damper b, N·s/m (0: spring VE).
    pub b: f64,
    /// The printed k_v.
    pub kv: PrintedKv,
    /// Coupling Ke, N/m.
    pub ke: f64,
    /// Coupling be, N·s/m.
    pub be: f64,
    /// Printed e_ss(∞), N.
    pub e_ss: f64,
}

const fn kv(text: &'static str, num: [f64; 3], den: [f64; 3]) -> PrintedKv {
    PrintedKv { text, num, den }
}

const fn ss(k: f64, b: f64, kv: PrintedKv, ke: f64, be: f64, e_ss: f64) -> PrintedSteadyState {
    PrintedSteadyState {
        k,
        b,
        kv,
        ke,
        be,
        e_ss,
    }
}

/// §4.5, (4-63), k = 1: "when Ke = 1 and be = 17, k_v is maximized, and
/// e_ss(∞) = 0.4355".
pub const TEXT_K1: PrintedSteadyState = ss(
    1.0,
    0.0,
    kv(
        "(0.02Ke − 7be)/(−62.381Ke − 0.02be + 11)",
        [0.02, -7.0, 0.0],
        [-62.381, -0.02, 11.0],
    ),
    1.0,
    17.0,
    0.4355,
);

/// Table 4-1, spring VE, k > 1.
#[rustfmt::skip]
pub const TABLE_4_1: [PrintedSteadyState; 9] = [
    ss(5.0, 0.0, kv("−2be/(−31.19Ke − 0.02be + 0.9)", [0.0, -2.0, 0.0], [-31.19, -0.02, 0.9]), 1.0, 17.0, 0.8978),
    ss(10.0, 0.0, kv("(0.02Ke − 7be)/(−62.381Ke − 0.01be + 1.1)", [0.02, -7.0, 0.0], [-62.381, -0.01, 1.1]), 1.0, 17.0, 0.5190),
    ss(15.0, 0.0, kv("(0.01Ke − be)/(−1871.436Ke − 0.02be + 2.9)", [0.01, -1.0, 0.0], [-1871.436, -0.02, 2.9]), 1.0, 17.0, -110.202),
    ss(20.0, 0.0, kv("(−0.03Ke + 3be)/(−249.53Ke − 0.07be + 2.2)", [-0.03, 3.0, 0.0], [-249.53, -0.07, 2.2]), 1.0, 17.0, -4.8866),
    ss(25.0, 0.0, kv("(−0.02Ke − 3be)/(−155.954Ke − 0.08be + 1.15)", [-0.02, -3.0, 0.0], [-155.954, -0.08, 1.15]), 1.0, 17.0, 3.0676),
    ss(30.0, 0.0, kv("(−0.01Ke + be)/(−3.743Ke − 0.78)", [-0.01, 1.0, 0.0], [-3.743, 0.0, -0.78]), 1.0, 14.8, -0.3065),
    ss(35.0, 0.0, kv("(−0.01Ke + be)/(−4.3667Ke + 0.78)", [-0.01, 1.0, 0.0], [-4.3667, 0.0, 0.78]), 1.0, 12.7, -0.40647),
    ss(40.0, 0.0, kv("be/(4.991Ke + 0.01be + 0.78)", [0.0, 1.0, 0.0], [4.991, 0.01, 0.78]), 1.0, 11.1, 0.53109),
    ss(43.0, 0.0, kv("200be/(−0.54Ke − 67)", [0.0, 200.0, 0.0], [-0.54, 0.0, -67.0]), 1.0, 10.3, -0.03286),
];

/// Table 4-2, spring VE, k < 1.
#[rustfmt::skip]
pub const TABLE_4_2: [PrintedSteadyState; 6] = [
    ss(0.5, 0.0, kv("(0.01Ke + be)/(−6.238Ke − 0.01be − 78)", [0.01, 1.0, 0.0], [-6.238, -0.01, -78.0]), 1.0, 17.0, -4.9694),
    ss(0.1, 0.0, kv("be/(−6.238Ke − 0.01be + 110)", [0.0, 1.0, 0.0], [-6.238, -0.01, 110.0]), 18.0, 17.3, -0.1423),
    ss(0.05, 0.0, kv("(Ke + 0.01be)/(−6.238Ke − be − 780)", [1.0, 0.01, 0.0], [-6.238, -1.0, -780.0]), 1.0, 17.0, -45.9754),
    ss(0.01, 0.0, kv("be/(−6.238Ke − 0.01be + 1100)", [0.0, 1.0, 0.0], [-6.238, -0.01, 1100.0]), 176.0, 19.9, 0.09656),
    ss(0.005, 0.0, kv("(0.01Ke + be)/(−6.238Ke − 0.01be − 7800)", [0.01, 1.0, 0.0], [-6.238, -0.01, -7800.0]), 401.0, 23.8, -371.9792),
    ss(0.001, 0.0, kv("be/(−6.238Ke − 0.01be + 0.11e5)", [0.0, 1.0, 0.0], [-6.238, -0.01, 11000.0]), 1224.0, 14.3, 235.86),
];

/// Table 4-3, spring-damper VE, k = 0.05 N/m.
#[rustfmt::skip]
pub const TABLE_4_3: [PrintedSteadyState; 6] = [
    ss(0.05, 0.05, kv("0.5(0.01Ke + be)/(−6.235Ke − 3be + 220)", [0.005, 0.5, 0.0], [-6.235, -3.0, 220.0]), 31.0, 8.9, 0.00326),
    ss(0.05, 0.5, kv("0.05(0.01Ke + be)/(−0.6095Ke − 3be + 22)", [0.0005, 0.05, 0.0], [-0.6095, -3.0, 22.0]), 11.0, 5.1, -0.0173),
    ss(0.05, 1.0, kv("0.5(0.01Ke + be)/(−5.895Ke − 11.89be + 220)", [0.005, 0.5, 0.0], [-5.895, -11.89, 220.0]), 24.0, 6.6, 0.0135),
    ss(0.05, 5.0, kv("0.5(0.01Ke + be)/(−4.795Ke − 599.99be + 220)", [0.005, 0.5, 0.0], [-4.795, -599.99, 220.0]), 46.0, 0.0, -2.4833),
    ss(0.05, 20.0, kv("0.5(0.01Ke + be)/(−9.795Ke + 200.01be + 220)", [0.005, 0.5, 0.0], [-9.795, 200.01, 220.0]), 22.0, 0.0, 41.0792),
    ss(0.05, 30.0, kv("0.5(0.01Ke + be)/(−7.795Ke − 11.89be + 220)", [0.005, 0.5, 0.0], [-7.795, -11.89, 220.0]), 13.0, 0.1, 1023.25),
];

/// Table 4-4, spring-damper VE, k = 1 N/m.
#[rustfmt::skip]
pub const TABLE_4_4: [PrintedSteadyState; 6] = [
    ss(1.0, 0.05, kv("10(0.01Ke + be)/(−124.75Ke + 2.1be + 220)", [0.1, 10.0, 0.0], [-124.75, 2.1, 220.0]), 2.0, 14.0, -0.0007),
    ss(1.0, 0.5, kv("2(0.01Ke + be)/(−24.99Ke − 1.02be + 40)", [0.02, 2.0, 0.0], [-24.99, -1.02, 40.0]), 1.0, 13.6, 0.0412),
    ss(1.0, 1.0, kv("(0.01Ke + be)/(−12.4759Ke + 0.01be + 22)", [0.01, 1.0, 0.0], [-12.4759, 0.01, 22.0]), 2.0, 6.8, -0.4237),
    ss(1.0, 5.0, kv("(0.01Ke + be)/(−12.4759Ke + 0.01be + 22)", [0.01, 1.0, 0.0], [-12.4759, 0.01, 22.0]), 2.0, 1.3, -2.2309),
    ss(1.0, 20.0, kv("(0.01Ke + be)/(−12.4759Ke + 0.01be + 22)", [0.01, 1.0, 0.0], [-12.4759, 0.01, 22.0]), 2.0, 0.3, -9.2336),
    ss(1.0, 30.0, kv("(0.01Ke + be)/(−12.4759Ke + 0.01be + 22)", [0.01, 1.0, 0.0], [-12.4759, 0.01, 22.0]), 2.0, 0.2, -13.4353),
];

/// Table 4-5, spring-damper VE, k = 30 N/m.
#[rustfmt::skip]
pub const TABLE_4_5: [PrintedSteadyState; 6] = [
    ss(30.0, 0.05, kv("6(0.01Ke + be)/(−74.862Ke − 0.01be + 4)", [0.06, 6.0, 0.0], [-74.862, -0.01, 4.0]), 0.0, 15.3, 0.03497),
    ss(30.0, 0.5, kv("6(0.01Ke + be)/(−74.862Ke − 0.3be + 4)", [0.06, 6.0, 0.0], [-74.862, -0.3, 4.0]), 0.0, 9.0, 0.0691),
    ss(30.0, 1.0, kv("3(0.01Ke + be)/(−37.428Ke − 0.03be + 2.2)", [0.03, 3.0, 0.0], [-37.428, -0.03, 2.2]), 0.0, 5.5, 0.043),
    ss(30.0, 5.0, kv("3(0.01Ke + be)/(−37.428Ke − 0.03be + 2.2)", [0.03, 3.0, 0.0], [-37.428, -0.03, 2.2]), 0.0, 1.3, 0.0407),
    ss(30.0, 20.0, kv("1.5(0.01Ke + be)/(−18.745Ke + 1.05be + 1.1)", [0.015, 1.5, 0.0], [-18.745, 1.05, 1.1]), 0.0, 0.3, 0.0515),
    ss(30.0, 30.0, kv("3(0.01Ke + be)/(−37.47Ke + 0.1be + 2.2)", [0.03, 3.0, 0.0], [-37.47, 0.1, 2.2]), 0.0, 0.2, 0.0404),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transient_tables_use_the_table_4_pairs() {
        // Every Table 5-3..5-5 row takes (Ke, be) from the Table 4-x row with its (k, b).
        for (t5, t4) in [
            (&TABLE_5_3[..], &TABLE_4_3[..]),
            (&TABLE_5_4[..], &TABLE_4_4[..]),
            (&TABLE_5_5[..], &TABLE_4_5[..]),
        ] {
            for r in t5 {
                let m = t4.iter().find(|s| s.k == r.k && s.b == r.b).unwrap();
                assert_eq!((m.ke, m.be), (r.ke, r.be), "k={} b={}", r.k, r.b);
            }
        }
        for r in &TABLE_5_1[1..] {
            let m = TABLE_4_1.iter().find(|s| s.k == r.k).unwrap();
            assert_eq!((m.ke, m.be), (r.ke, r.be));
        }
        for r in &TABLE_5_2 {
            let m = TABLE_4_2.iter().find(|s| s.k == r.k).unwrap();
            assert_eq!((m.ke, m.be), (r.ke, r.be));
        }
    }

    #[test]
    fn printed_kv_evaluates() {
        // (4-63) at Ke = 1, be = 17: (0.02 − 119)/(−62.381 − 0.34 + 11).
        let v = TEXT_K1.kv.eval(1.0, 17.0).unwrap();
        assert!((v - (-118.98 / -51.721)).abs() < 1e-12);
    }
}
