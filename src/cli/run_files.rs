//! Where a run's files are: one run directory (what `run` writes), or the several
//! directories a session started by hand leaves (each client's `--out` and the
//! server's `session-N` directory), read as they are.

use anyhow::{bail, Result};
use std::path::{Path, PathBuf};

/// The files a recorded run consists of.
pub const RUN_FILES: [&str; 5] = [
    "manifest.json",
    "user1.csv",
    "user2.csv",
    "server.csv",
    "session.json",
];

/// A run's directories; the first is where results (`check.json`, plots) go.
#[derive(Debug, Clone)]
pub struct RunFiles {
    dirs: Vec<PathBuf>,
}

impl RunFiles {
    /// The run in `dirs` (at least one). A run file found in two of them is refused:
    /// which recording is meant would be a guess.
    pub fn new(dirs: &[PathBuf]) -> Result<RunFiles> {
        let Some(first) = dirs.first() else {
            bail!("no run directory given");
        };
        for d in dirs {
            if !d.is_dir() {
                bail!("{}: no such directory", d.display());
            }
        }
        for name in RUN_FILES {
            let holders: Vec<String> = dirs
                .iter()
                .filter(|d| d.join(name).exists())
                .map(|d| d.display().to_string())
                .collect();
            if holders.len() > 1 {
                bail!(
                    "{name} is in {} directories ({}); give each recording once",
                    holders.len(),
                    holders.join(", ")
                );
            }
        }
        let _ = first;
        Ok(RunFiles {
            dirs: dirs.to_vec(),
        })
    }

    /// The single run directory `dir`.
    pub fn one(dir: &Path) -> RunFiles {
        RunFiles {
            dirs: vec![dir.to_path_buf()],
        }
    }

    /// The directory results are written to (the first one).
    pub fn out_dir(&self) -> &Path {
        &self.dirs[0]
    }

    /// Where `name` is: the directory that holds it, else (missing) the first one, so
    /// that the error names the run directory.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dirs
            .iter()
            .map(|d| d.join(name))
            .find(|p| p.exists())
            .unwrap_or_else(|| self.dirs[0].join(name))
    }

    /// The directories, for messages.
    pub fn describe(&self) -> String {
        self.dirs
            .iter()
            .map(|d| d.display().to_string())
            .collect::<Vec<_>>()
            .join(" + ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("hapticnet-runfiles-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn files_are_found_across_directories_and_duplicates_refused() {
        let (a, b) = (tmp("a"), tmp("b"));
        std::fs::write(a.join("user1.csv"), "x").unwrap();
        std::fs::write(b.join("user2.csv"), "x").unwrap();
        let f = RunFiles::new(&[a.clone(), b.clone()]).unwrap();
        assert_eq!(f.path("user1.csv"), a.join("user1.csv"));
        assert_eq!(f.path("user2.csv"), b.join("user2.csv"));
        assert_eq!(
            f.path("server.csv"),
            a.join("server.csv"),
            "missing: the first dir"
        );
        assert_eq!(f.out_dir(), a.as_path());
        std::fs::write(a.join("user2.csv"), "x").unwrap();
        let e = RunFiles::new(&[a.clone(), b.clone()]).unwrap_err();
        assert!(
            e.to_string().contains("user2.csv is in 2 directories"),
            "{e}"
        );
        assert!(RunFiles::new(&[]).is_err());
        assert!(RunFiles::new(&[a.join("nope")]).is_err());
    }
}
