//! Helpers shared by the integration tests: the binary, scratch directories,
//! running a subcommand, reading a recorded column.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The hapticnet binary under test.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_hapticnet")
}

/// A fresh scratch directory for test `name` (removed first if it exists).
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hapticnet-it-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs `hapticnet ARGS --out DIR`, asserts success, returns stdout.
pub fn run_ok(args: &[&str], dir: &Path) -> String {
    let out = Command::new(bin())
        .args(args)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{args:?}: {text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

/// One numeric column of a recorded CSV.
pub fn column(path: &Path, name: &str) -> Vec<f64> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    let i = h.iter().position(|c| c == name).unwrap();
    r.records()
        .map(|x| x.unwrap()[i].parse().unwrap())
        .collect()
}
