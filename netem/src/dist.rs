//! netem's jitter distribution tables and `tabledist()`.
//!
//! Linux netem does not compute distributions: `tc` loads a table of 4096 `s16`
//! values (the inverse CDF sampled at evenly spaced quantiles, scaled by
//! `NETEM_DIST_SCALE` = 8192 and clamped to the `s16` range) that iproute2's
//! generators `normal`, `pareto` and `paretonormal` print, and the kernel picks
//! `table[rnd % 4096]`. This module builds the same tables at start-up with the
//! same construction. The one difference: iproute2 finds the normal quantiles
//! by scanning x in steps of 0.00005 and `erf`, this module evaluates the
//! inverse normal CDF directly (Wichura's AS241, ~1e-16 relative error), so an
//! entry can differ from the shipped `normal.dist` by one unit (1/8192 sigma).
//! The pareto part is the same closed form as iproute2's.

use crate::config::Distribution;
use std::sync::OnceLock;

/// netem's fixed-point scale of table entries (`NETEM_DIST_SCALE`).
pub const DIST_SCALE: i64 = 8192;

/// Entries in each table (iproute2's `TABLESIZE / 4`).
pub const TABLE_LEN: usize = 4096;

/// iproute2's generator resolution.
const GEN_SIZE: usize = 16384;

/// The table for `d`, or `None` for uniform (netem's "no table").
pub fn table(d: Distribution) -> Option<&'static [i16]> {
    static NORMAL: OnceLock<Vec<i16>> = OnceLock::new();
    static PARETO: OnceLock<Vec<i16>> = OnceLock::new();
    static PARETONORMAL: OnceLock<Vec<i16>> = OnceLock::new();
    match d {
        Distribution::Uniform => None,
        Distribution::Normal => Some(NORMAL.get_or_init(normal_table)),
        Distribution::Pareto => Some(PARETO.get_or_init(pareto_table)),
        Distribution::ParetoNormal => Some(PARETONORMAL.get_or_init(paretonormal_table)),
    }
}

/// The kernel's `tabledist(mu, sigma, ...)` for an already drawn (correlated)
/// random `rnd`: uniform in `[mu - sigma, mu + sigma)` without a table, else
/// `mu + sigma * table[rnd % size] / 8192` in the kernel's rounding.
pub fn tabledist(mu_ns: i64, sigma_ns: i64, rnd: u32, table: Option<&[i16]>) -> i64 {
    if sigma_ns == 0 {
        return mu_ns;
    }
    let Some(t) = table.filter(|t| !t.is_empty()) else {
        let width = (2 * sigma_ns) as u64; // sigma <= i32::MAX, so this fits in u32
        return (u64::from(rnd) % width) as i64 + mu_ns - sigma_ns;
    };
    let t = i64::from(t[rnd as usize % t.len()]);
    let mut x = (sigma_ns % DIST_SCALE) * t;
    if x >= 0 {
        x += DIST_SCALE / 2;
    } else {
        x -= DIST_SCALE / 2;
    }
    x / DIST_SCALE + (sigma_ns / DIST_SCALE) * t + mu_ns
}

fn clamp_i16(v: i64) -> i16 {
    v.clamp(i64::from(i16::MIN), i64::from(i16::MAX)) as i16
}

/// rint(): round half to even, as C's default rounding mode.
fn rint(x: f64) -> i64 {
    x.round_ties_even() as i64
}

/// The normal quantile iproute2's generator stores at index `i` of its
/// 16384-entry scan: the upper edge of `rint(16384 * Phi(x)) == i`.
fn normal_quantile(i: usize) -> f64 {
    inverse_normal_cdf((i as f64 + 0.5) / GEN_SIZE as f64)
}

fn normal_table() -> Vec<i16> {
    (0..GEN_SIZE)
        .step_by(4)
        .map(|i| clamp_i16(rint(normal_quantile(i) * DIST_SCALE as f64)))
        .collect()
}

/// iproute2's pareto entry for generator index `i` (alpha = 3, minus the mean
/// 1.5, times 4/3, capped at 32767).
fn pareto_value(i: i64) -> i64 {
    let u = i as f64 / 65536.0;
    let v = (1.0 / u.powf(1.0 / 3.0) - 1.5) * (4.0 / 3.0) * DIST_SCALE as f64;
    rint(v.min(32767.0))
}

fn pareto_table() -> Vec<i16> {
    (0..TABLE_LEN as i64)
        .map(|j| clamp_i16(pareto_value(65536 - 16 * j)))
        .collect()
}

fn paretonormal_table() -> Vec<i16> {
    (0..GEN_SIZE)
        .step_by(4)
        .map(|i| {
            let norm = rint(normal_quantile(i) * DIST_SCALE as f64);
            let par = pareto_value(65536 - 4 * i as i64);
            // C integer division truncates toward zero, as Rust's does.
            clamp_i16((norm + 3 * par) / 4)
        })
        .collect()
}

/// The inverse of the standard normal CDF (Wichura 1988, algorithm AS241
/// PPND16). `p` in (0, 1); 0 and 1 give -inf and +inf.
// The coefficients are kept digit for digit as published.
#[allow(clippy::excessive_precision, clippy::inconsistent_digit_grouping)]
pub fn inverse_normal_cdf(p: f64) -> f64 {
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        let num = ((((((r * 2509.080_928_730_122_7 + 33_430.575_583_588_128) * r
            + 67_265.770_927_008_7)
            * r
            + 45_921.953_931_549_87)
            * r
            + 13_731.693_765_509_461)
            * r
            + 1_971.590_950_306_551_4)
            * r
            + 133.141_667_891_784_38)
            * r
            + 3.387_132_872_796_366_5;
        let den = ((((((r * 5_226.495_278_852_546 + 28_729.085_735_721_943) * r
            + 39_307.895_800_092_71)
            * r
            + 21_213.794_301_586_596)
            * r
            + 5_394.196_021_424_751)
            * r
            + 687.187_007_492_057_9)
            * r
            + 42.313_330_701_600_91)
            * r
            + 1.0;
        return q * num / den;
    }
    let r = if q < 0.0 { p } else { 1.0 - p };
    let mut r = (-r.ln()).sqrt();
    let val = if r <= 5.0 {
        r -= 1.6;
        let num = ((((((r * 7.745_450_142_783_414e-4 + 0.022_723_844_989_269_184) * r
            + 0.241_780_725_177_450_6)
            * r
            + 1.270_458_252_452_368_4)
            * r
            + 3.647_848_324_763_204_5)
            * r
            + 5.769_497_221_460_691)
            * r
            + 4.630_337_846_156_545)
            * r
            + 1.423_437_110_749_683_5;
        let den = ((((((r * 1.050_750_071_644_416_9e-9 + 5.475_938_084_995_345e-4) * r
            + 0.015_198_666_563_616_457)
            * r
            + 0.148_103_976_427_480_08)
            * r
            + 0.689_767_334_985_1)
            * r
            + 1.676_384_830_183_803_8)
            * r
            + 2.053_191_626_637_759)
            * r
            + 1.0;
        num / den
    } else {
        r -= 5.0;
        let num = ((((((r * 2.010_334_399_292_288_1e-7 + 2.711_555_568_743_487_6e-5) * r
            + 0.001_242_660_947_388_078_4)
            * r
            + 0.026_532_189_526_576_124)
            * r
            + 0.296_560_571_828_504_9)
            * r
            + 1.784_826_539_917_291_3)
            * r
            + 5.463_784_911_164_114)
            * r
            + 6.657_904_643_501_103;
        let den = ((((((r * 2.044_263_103_389_939_7e-15 + 1.421_511_758_316_446e-7) * r
            + 1.846_318_317_510_054_8e-5)
            * r
            + 7.868_691_311_456_133e-4)
            * r
            + 0.014_875_361_290_850_615)
            * r
            + 0.136_929_880_922_735_8)
            * r
            + 0.599_832_206_555_888)
            * r
            + 1.0;
        num / den
    };
    if q < 0.0 {
        -val
    } else {
        val
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_normal_known_values() {
        let cases = [
            (0.5, 0.0),
            (0.975, 1.959_963_984_540_054),
            (0.841_344_746_068_542_9, 1.0),
            (0.022_750_131_948_179_2, -2.0),
            (1e-10, -6.361_340_902_404_056),
            (1.0 - 1e-6, 4.753_424_308_822_899),
        ];
        for (p, x) in cases {
            let got = inverse_normal_cdf(p);
            assert!((got - x).abs() < 1e-9, "p={p}: {got} vs {x}");
        }
    }

    fn mean_sd(t: &[i16]) -> (f64, f64) {
        let n = t.len() as f64;
        let m = t.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let v = t.iter().map(|&v| (f64::from(v) - m).powi(2)).sum::<f64>() / n;
        (m / DIST_SCALE as f64, v.sqrt() / DIST_SCALE as f64)
    }

    #[test]
    fn tables_have_netem_shape() {
        for d in [
            Distribution::Normal,
            Distribution::Pareto,
            Distribution::ParetoNormal,
        ] {
            let t = table(d).unwrap();
            assert_eq!(t.len(), TABLE_LEN);
            assert!(t.windows(2).all(|w| w[0] <= w[1]), "{d} table sorted");
        }
        let n = table(Distribution::Normal).unwrap();
        // The lowest quantile is below -4 sigma: clamped as in normal.dist.
        assert_eq!(n[0], i16::MIN);
        // Entry 1 is the 4.5/16384 quantile.
        assert_eq!(
            n[1],
            rint(inverse_normal_cdf(4.5 / 16384.0) * 8192.0) as i16
        );
        let (m, sd) = mean_sd(n);
        assert!(m.abs() < 0.01 && (sd - 1.0).abs() < 0.01, "normal {m} {sd}");
        let p = table(Distribution::Pareto).unwrap();
        assert_eq!(p[0], -5461); // (1 - 1.5) * 4/3 * 8192
        assert_eq!(*p.last().unwrap(), 32767);
        let (m, _) = mean_sd(p);
        assert!(m.abs() < 0.05, "pareto mean {m}");
    }

    #[test]
    fn tabledist_matches_kernel_arithmetic() {
        // No jitter: exactly mu.
        assert_eq!(tabledist(5_000, 0, 123, None), 5_000);
        // Uniform: rnd % (2 sigma) + mu - sigma.
        assert_eq!(tabledist(10_000, 1_000, 0, None), 9_000);
        assert_eq!(tabledist(10_000, 1_000, 1999, None), 10_999);
        assert_eq!(tabledist(10_000, 1_000, 2000, None), 9_000);
        // Table: t = 8192 is exactly one sigma.
        let t = [8192i16, -8192];
        assert_eq!(tabledist(10_000, 3_000, 0, Some(&t)), 13_000);
        assert_eq!(tabledist(10_000, 3_000, 1, Some(&t)), 7_000);
    }
}
