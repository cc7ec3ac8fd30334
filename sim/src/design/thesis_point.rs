//! The thesis's own (Ke, be) pick for a VE, from the text of §4.5 and Tables
//! 4-1..4-5, for marking on design maps.

use crate::transient::thesis_data::{
    TABLE_4_1, TABLE_4_2, TABLE_4_3, TABLE_4_4, TABLE_4_5, TEXT_K1,
};

/// The thesis's printed pick `(Ke, be)` for VE spring `k` (N/m) and damper `b`
/// (N·s/m), if the thesis gives one. Tables 4-3..4-5 list several candidates for
/// one VE; the first listed is returned.
pub fn thesis_pick(k: f64, b: f64) -> Option<(f64, f64)> {
    std::iter::once(&TEXT_K1)
        .chain(TABLE_4_1.iter())
        .chain(TABLE_4_2.iter())
        .chain(TABLE_4_3.iter())
        .chain(TABLE_4_4.iter())
        .chain(TABLE_4_5.iter())
        .find(|r| r.k == k && r.b == b)
        .map(|r| (r.ke, r.be))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_picks() {
        assert_eq!(thesis_pick(1.0, 0.0), Some((1.0, 17.0)));
        assert_eq!(thesis_pick(30.0, 0.0), Some((1.0, 14.8)));
        assert_eq!(thesis_pick(12345.0, 0.0), None);
    }
}
