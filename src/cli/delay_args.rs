//! Flags shared by `predict`, `design` and `margin` for which loop is analysed:
//! the axis (`--axis x|y|z`).

use anyhow::{bail, Result};
use clap::Args;
use sim::plant::{Axis, PlantSpec};

/// Which axis's loop to analyse.
#[derive(Debug, Clone, Default, Args)]
pub struct DelayArgs {
    /// Axis whose loop is analysed, with that axis's plant (x, y or z). Default: the
    /// axis a plant name fixes (thesis-y → y), else x. A conflicting plant name
    /// (--plant thesis-y --axis z) is an error.
    #[arg(long, value_parser = parse_axis)]
    pub axis: Option<Axis>,
}

fn parse_axis(s: &str) -> Result<Axis, String> {
    match s {
        "x" => Ok(Axis::X),
        "y" => Ok(Axis::Y),
        "z" => Ok(Axis::Z),
        o => Err(format!("unknown axis '{o}' (expected x, y or z)")),
    }
}

/// The axis a plant name fixes (`thesis-y` → y), if any.
pub fn fixed_axis(p: &PlantSpec) -> Option<Axis> {
    match p {
        PlantSpec::Thesis(a) | PlantSpec::Derived(a) => Some(*a),
        _ => None,
    }
}

impl DelayArgs {
    /// The axis to analyse for `plant`: `--axis`, else the plant's own, else x; an
    /// error when both are given and differ (the loop on one axis has one plant).
    pub fn axis_for(&self, plant: &PlantSpec) -> Result<Axis> {
        match (self.axis, fixed_axis(plant)) {
            (Some(a), Some(b)) if a != b => bail!(
                "--plant {} is the {}-axis plant but --axis {} was asked for; use --plant {}",
                plant.name(),
                b.suffix(),
                a.suffix(),
                match plant {
                    PlantSpec::Derived(_) => format!("derived-{}", a.suffix()),
                    _ => format!("thesis-{}", a.suffix()),
                }
            ),
            (Some(a), _) => Ok(a),
            (None, Some(b)) => Ok(b),
            (None, None) => Ok(Axis::X),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_rules() {
        let y = PlantSpec::parse("thesis-y").unwrap();
        let none = DelayArgs { axis: None };
        assert_eq!(none.axis_for(&y).unwrap(), Axis::Y);
        assert_eq!(
            none.axis_for(&PlantSpec::parse("first-order").unwrap())
                .unwrap(),
            Axis::X
        );
        let z = DelayArgs {
            axis: Some(Axis::Z),
        };
        assert!(z.axis_for(&y).is_err());
        assert_eq!(
            z.axis_for(&PlantSpec::parse("thesis-z").unwrap()).unwrap(),
            Axis::Z
        );
        assert_eq!(
            z.axis_for(&PlantSpec::parse("first-order").unwrap())
                .unwrap(),
            Axis::Z
        );
    }
}
