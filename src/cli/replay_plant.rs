//! `--plant replay:DIR[:USER]`: a recorded hand played into the loop again
//! (`sim::device::replay` says what that means for a closed loop). This shell reads
//! the recording — `DIR/manifest.json` for its config (plant, period) and
//! `DIR/user<U>.csv` for the force `R_x` per tick — and hands the samples to sim.
//!
//! `replay:DIR` replays both users' hands (offline: `simulate`, `predict`);
//! `replay:DIR:1` or `:2` one user's. A networked run (`run`, `server`) replays one
//! user: the client of that user is given the samples (`--profile-csv`), and its
//! manifest records them, so `check` replays the new run as any other.

use anyhow::{Context, Result};
use sim::device::RecordedHand;
use sim::netloop::record::UserRow;
use sim::netloop::LoopConfig;
use sim::plant::PlantSpec;
use std::path::{Path, PathBuf};

/// A `replay:` plant name: the recording's directory and the users replayed.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayName {
    /// The recording's directory (it holds `manifest.json`).
    pub dir: PathBuf,
    /// Users replayed, 1 and/or 2.
    pub users: Vec<usize>,
}

/// Parses `replay:DIR[:USER]`; None for any other plant name.
pub fn parse(name: &str) -> Option<ReplayName> {
    let rest = name.strip_prefix("replay:")?;
    let (dir, users) = match rest.rsplit_once(':') {
        Some((d, "1")) => (d, vec![1]),
        Some((d, "2")) => (d, vec![2]),
        _ => (rest, vec![1, 2]),
    };
    Some(ReplayName {
        dir: PathBuf::from(dir),
        users,
    })
}

/// The recording's config (`DIR/manifest.json`).
fn recorded_config(dir: &Path) -> Result<LoopConfig> {
    let p = dir.join("manifest.json");
    let text =
        std::fs::read_to_string(&p).with_context(|| format!("replay: read {}", p.display()))?;
    let man: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("replay: parse {}", p.display()))?;
    serde_json::from_value(man["config"].clone())
        .with_context(|| format!("replay: {} has no loop config", p.display()))
}

/// The hands of `r`'s users.
pub fn load(r: &ReplayName) -> Result<Vec<RecordedHand>> {
    let rec = recorded_config(&r.dir)?;
    r.users
        .iter()
        .map(|&u| {
            let p = r.dir.join(format!("user{u}.csv"));
            let rows = recorder::read_rows::<UserRow>(&p, rec.axes)
                .map_err(|e| anyhow::anyhow!("replay: {e}"))?;
            Ok(RecordedHand::new(
                &rec,
                u,
                rows.iter().map(|row| row.r[0]).collect(),
            )?)
        })
        .collect()
}

/// The plant of a `--plant` name: a `replay:` name's is the recording's (user 1's,
/// or the one user replayed); any other name is parsed as usual.
pub fn plant_spec(name: &str) -> Result<PlantSpec> {
    match parse(name) {
        Some(r) => {
            let rec = recorded_config(&r.dir)?;
            Ok(rec.plants[r.users[0] - 1].clone())
        }
        None => Ok(PlantSpec::parse(name).context("--plant")?),
    }
}

/// Plays the hands of a `replay:` plant name into `cfg` (after its profiles were
/// set: a replayed user's profile is the recording's); nothing for another name.
pub fn apply(name: &str, cfg: &mut LoopConfig) -> Result<()> {
    if let Some(r) = parse(name) {
        for h in load(&r)? {
            h.apply(cfg).context("--plant replay")?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_with_and_without_a_user() {
        assert_eq!(
            parse("replay:runs/a"),
            Some(ReplayName {
                dir: "runs/a".into(),
                users: vec![1, 2]
            })
        );
        assert_eq!(parse("replay:/x:y/z:2").unwrap().users, vec![2]);
        assert_eq!(
            parse("replay:/x:y/z:2").unwrap().dir,
            PathBuf::from("/x:y/z")
        );
        assert_eq!(parse("thesis-x"), None);
    }
}
