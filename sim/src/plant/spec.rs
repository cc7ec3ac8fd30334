//! Plants selectable by name everywhere (`--plant NAME`).
//!
//! | name | meaning |
//! |---|---|
//! | `thesis-x`, `thesis-y`, `thesis-z` | the printed, rounded velocity/force TFs (2-98), (2-100), (2-102) |
//! | `derived-x`, `derived-y`, `derived-z` | computed from the chapter-2 parameters ([`crate::phantom`]) |
//! | `first-order` or `first-order:K,m,b` | §3.5.1 benchmark `K/(m s + b)`; default K = 1, m = 1 kg, b = 1 N·s/m |
//! | `tf:NUM/DEN` | user velocity/force TF in `s`, descending coefficients, e.g. `tf:22.53,0/1,304,304` |
//! | `nonlinear` | the nonlinear 3-DOF PHANToM (simulation only; predicted with `derived-*`) |

use crate::lti::Tf;
use crate::plant::Axis;
use serde::{Deserialize, Serialize};

/// Why a plant name or transfer function was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The name matches no known plant.
    #[error("unknown plant '{0}' (expected thesis-x|y|z, derived-x|y|z, first-order[:K,m,b], tf:NUM/DEN or nonlinear)")]
    Unknown(String),
    /// A number in the spec did not parse or is not finite.
    #[error("bad number '{0}' in plant spec")]
    BadNumber(String),
    /// The transfer function is not strictly proper, or its denominator is zero.
    #[error("plant transfer function must be strictly proper with a non-zero denominator: {0}")]
    NotStrictlyProper(String),
    /// The nonlinear model refused its parameters.
    #[error("nonlinear PHANToM: {0}")]
    Nonlinear(String),
    /// A first-order plant with non-positive mass.
    #[error("first-order plant needs m > 0 (got {0})")]
    BadMass(f64),
    /// A finite number outside [`PLANT_COEFF_RANGE`].
    #[error(
        "plant coefficient {0} is outside the supported range: 0 or 1e-12..=1e12 in magnitude"
    )]
    CoefficientOutOfRange(String),
    /// More coefficients than [`MAX_PLANT_COEFFS`] in one polynomial.
    #[error("a plant polynomial has {0} coefficients; at most {max} are supported", max = MAX_PLANT_COEFFS)]
    TooManyCoefficients(usize),
}

/// Supported magnitude of a plant coefficient: 0, or 1e-12..=1e12. `tf:1e308/...`
/// overflowed the discretisation to NaN (issue #13); the thesis's plants have
/// coefficients between 1e-3 and 1e5.
pub const PLANT_COEFF_RANGE: (f64, f64) = (1e-12, 1e12);

/// Most coefficients in one plant polynomial (degree 19): the loop's state grows
/// with the plant order and the eigenvalue routine is O(n³).
pub const MAX_PLANT_COEFFS: usize = 20;

/// A device plant chosen by name. See the module docs for the names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum PlantSpec {
    /// Printed thesis TF for an axis.
    Thesis(Axis),
    /// TF derived from the chapter-2 parameters for an axis.
    Derived(Axis),
    /// `K/(m s + b)`: gain, mass (kg), damping (N·s/m).
    FirstOrder {
        /// Gain K.
        k: f64,
        /// Mass m in kg.
        m: f64,
        /// Damping b in N·s/m.
        b: f64,
    },
    /// User-supplied velocity/force TF, descending coefficients in `s`.
    UserTf {
        /// Numerator, descending.
        num: Vec<f64>,
        /// Denominator, descending.
        den: Vec<f64>,
    },
    /// The nonlinear 3-DOF PHANToM model (linear predictions use `derived-*`).
    Nonlinear,
}

fn parse_list(s: &str) -> Result<Vec<f64>, PlantError> {
    let n = s.split(',').count();
    if n > MAX_PLANT_COEFFS {
        return Err(PlantError::TooManyCoefficients(n));
    }
    s.split(',')
        .map(|t| {
            let t = t.trim();
            let v = t
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| PlantError::BadNumber(t.to_string()))?;
            let (lo, hi) = PLANT_COEFF_RANGE;
            if v != 0.0 && !(lo..=hi).contains(&v.abs()) {
                return Err(PlantError::CoefficientOutOfRange(t.to_string()));
            }
            Ok(v)
        })
        .collect()
}

impl PlantSpec {
    /// Parses a plant name (see module docs).
    pub fn parse(name: &str) -> Result<PlantSpec, PlantError> {
        let axis = |c: &str| match c {
            "x" => Some(Axis::X),
            "y" => Some(Axis::Y),
            "z" => Some(Axis::Z),
            _ => None,
        };
        if let Some(a) = name.strip_prefix("thesis-").and_then(axis) {
            return Ok(PlantSpec::Thesis(a));
        }
        if let Some(a) = name.strip_prefix("derived-").and_then(axis) {
            return Ok(PlantSpec::Derived(a));
        }
        if name == "nonlinear" {
            return Ok(PlantSpec::Nonlinear);
        }
        if name == "first-order" {
            return Ok(PlantSpec::FirstOrder {
                k: 1.0,
                m: 1.0,
                b: 1.0,
            });
        }
        if let Some(rest) = name.strip_prefix("first-order:") {
            let v = parse_list(rest)?;
            if v.len() != 3 {
                return Err(PlantError::BadNumber(rest.to_string()));
            }
            if v[1] <= 0.0 {
                return Err(PlantError::BadMass(v[1]));
            }
            return Ok(PlantSpec::FirstOrder {
                k: v[0],
                m: v[1],
                b: v[2],
            });
        }
        if let Some(rest) = name.strip_prefix("tf:") {
            let (n, d) = rest
                .split_once('/')
                .ok_or_else(|| PlantError::Unknown(name.to_string()))?;
            let spec = PlantSpec::UserTf {
                num: parse_list(n)?,
                den: parse_list(d)?,
            };
            let tf = spec.velocity_tf(Axis::X);
            if !tf.is_strictly_proper() || tf.den.is_zero() || tf.den.degree() == 0 {
                return Err(PlantError::NotStrictlyProper(rest.to_string()));
            }
            return Ok(spec);
        }
        Err(PlantError::Unknown(name.to_string()))
    }

    /// The canonical name (round-trips through [`PlantSpec::parse`]).
    pub fn name(&self) -> String {
        let join = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x}"))
                .collect::<Vec<_>>()
                .join(",")
        };
        match self {
            PlantSpec::Thesis(a) => format!("thesis-{}", a.suffix()),
            PlantSpec::Derived(a) => format!("derived-{}", a.suffix()),
            PlantSpec::FirstOrder { k, m, b } => format!("first-order:{k},{m},{b}"),
            PlantSpec::UserTf { num, den } => format!("tf:{}/{}", join(num), join(den)),
            PlantSpec::Nonlinear => "nonlinear".to_string(),
        }
    }

    /// The linear velocity/force transfer function (m/s per N) in `s` used for
    /// prediction, for the given axis. Axis-specific names (`thesis-y`) ignore `axis`;
    /// axis-free plants (`first-order`, `tf:`) are the same on every axis; `nonlinear`
    /// is predicted with `derived-<axis>`.
    pub fn velocity_tf(&self, axis: Axis) -> Tf {
        match self {
            PlantSpec::Thesis(a) => crate::phantom::transfer::thesis_velocity_tf(*a),
            PlantSpec::Derived(a) => crate::phantom::transfer::derived_velocity_tf(*a),
            PlantSpec::FirstOrder { k, m, b } => Tf::s(&[*k], &[*m, *b]),
            PlantSpec::UserTf { num, den } => Tf::s(num, den),
            PlantSpec::Nonlinear => crate::phantom::transfer::derived_velocity_tf(axis),
        }
    }

    /// For multi-axis runs: the TF this plant uses on `axis`. An axis-specific name
    /// (`thesis-x`) selects the matching family member on the other axes
    /// (`thesis-y`, `thesis-z`), since the device has one TF per axis.
    pub fn velocity_tf_on(&self, axis: Axis) -> Tf {
        match self {
            PlantSpec::Thesis(_) => PlantSpec::Thesis(axis).velocity_tf(axis),
            PlantSpec::Derived(_) => PlantSpec::Derived(axis).velocity_tf(axis),
            other => other.velocity_tf(axis),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for n in [
            "thesis-x",
            "thesis-z",
            "derived-y",
            "first-order:1,0.5,2",
            "tf:22.53,0/1,304,304",
            "nonlinear",
        ] {
            let p = PlantSpec::parse(n).unwrap();
            assert_eq!(PlantSpec::parse(&p.name()).unwrap(), p, "{n}");
        }
    }

    #[test]
    fn bad_names_are_errors() {
        assert!(matches!(
            PlantSpec::parse("thesis-w"),
            Err(PlantError::Unknown(_))
        ));
        assert!(PlantSpec::parse("tf:1,2/1").is_err());
        assert!(PlantSpec::parse("tf:nan/1,2").is_err());
        for bad in [
            "tf:1e308/1,2,3",
            "tf:1e-300/1,2",
            "tf:1/1e300,2",
            "first-order:1e13,1,1",
        ] {
            assert!(
                matches!(
                    PlantSpec::parse(bad),
                    Err(PlantError::CoefficientOutOfRange(_))
                ),
                "{bad}"
            );
        }
        assert!(
            PlantSpec::parse("tf:1e12/1e-12,1,0").is_ok(),
            "at the limits"
        );
        let long = format!("tf:1/{}", vec!["1"; 21].join(","));
        assert!(matches!(
            PlantSpec::parse(&long),
            Err(PlantError::TooManyCoefficients(21))
        ));
        assert!(PlantSpec::parse("first-order:1,0,1").is_err());
        assert!(PlantSpec::parse("").is_err());
    }
}
