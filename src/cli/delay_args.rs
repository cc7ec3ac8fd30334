//! Flags shared by `predict`, `design` and `margin` for which loop is analysed:
//! the axis (`--axis x|y|z`) and the force-path delays (`--uplink-ticks`,
//! `--downlink-ticks`; model in `sim::netloop::charpoly`).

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
    /// Uplink delay u, ticks (client to server): `U` for both users or `U1,U2`.
    /// The cross path becomes d + u_j + w_i.
    #[arg(long, value_parser = parse_pair)]
    pub uplink_ticks: Option<[usize; 2]>,
    /// Downlink delay w, ticks (server to client): `W` for both users or `W1,W2`.
    #[arg(long, value_parser = parse_pair)]
    pub downlink_ticks: Option<[usize; 2]>,
}

pub(crate) fn parse_pair(s: &str) -> Result<[usize; 2], String> {
    let v: Vec<usize> = s
        .split(',')
        .map(|t| t.trim().parse::<usize>().map_err(|e| format!("'{t}': {e}")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [a] => Ok([a, a]),
        [a, b] => Ok([a, b]),
        _ => Err(format!("'{s}': expected N or N1,N2 ticks")),
    }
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
    /// Sets the force-path delays of `cfg` from the flags (unset flags leave them)
    /// and validates the result.
    pub fn apply(&self, cfg: &mut sim::netloop::LoopConfig) -> Result<()> {
        if let Some(u) = self.uplink_ticks {
            cfg.uplink = u;
        }
        if let Some(w) = self.downlink_ticks {
            cfg.downlink = w;
        }
        cfg.validate()
            .map_err(|e| anyhow::anyhow!("invalid uplink/downlink delays: {e}"))
    }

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
        let none = DelayArgs::default();
        assert_eq!(none.axis_for(&y).unwrap(), Axis::Y);
        assert_eq!(
            none.axis_for(&PlantSpec::parse("first-order").unwrap())
                .unwrap(),
            Axis::X
        );
        let z = DelayArgs {
            axis: Some(Axis::Z),
            ..DelayArgs::default()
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
