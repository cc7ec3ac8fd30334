//! Only the active axes' columns are recorded (issue #16): an x-only run's files
//! have no `_y`/`_z` columns, a three-axis run keeps all three, `check` and
//! `export` read both these files and the older all-axes layout by header name, and
//! a file without a column the run needs is refused with the column and file named.
//! Lockstep runs of the thesis preset (500 ticks), so nothing depends on wall time.

mod common;
use common::{bin, run_ok, tmp};
use sim::netloop::record::{ServerRow, UserRow, ALL_AXES};
use std::path::Path;
use std::process::{Command, Output};

const FILES: [&str; 3] = ["user1.csv", "user2.csv", "server.csv"];

fn header(path: &Path) -> Vec<String> {
    let mut r = csv::Reader::from_path(path).unwrap();
    r.headers().unwrap().iter().map(str::to_string).collect()
}

/// A lockstep run of the thesis preset, 5 s (500 ticks), with extra `args`.
fn thesis_run(name: &str, args: &[&str]) -> std::path::PathBuf {
    let dir = tmp(name);
    let mut a = vec!["run", "--preset", "thesis", "--duration", "5"];
    a.extend_from_slice(args);
    let text = run_ok(&a, &dir);
    assert!(text.contains("replay: holds"), "{text}");
    dir
}

fn hapticnet(args: &[&str], dir: &Path) -> Output {
    Command::new(bin()).args(args).arg(dir).output().unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Copies the run's manifest and session files, and rewrites its CSVs with `edit`.
fn copy_run(from: &Path, to: &Path, edit: impl Fn(&str, &Path, &Path)) {
    std::fs::create_dir_all(to).unwrap();
    for f in ["manifest.json", "session.json"] {
        if from.join(f).exists() {
            std::fs::copy(from.join(f), to.join(f)).unwrap();
        }
    }
    for f in FILES {
        edit(f, &from.join(f), &to.join(f));
    }
}

/// The same recording in the layout written before only active axes were: all
/// three axes' columns, y and z zero.
fn as_all_axes(name: &str, from: &Path, to: &Path) {
    let x = [true, false, false];
    if name == "server.csv" {
        let rows = recorder::read_rows::<ServerRow>(from, x).unwrap();
        recorder::write_rows(to, &rows, ALL_AXES).unwrap();
    } else {
        let rows = recorder::read_rows::<UserRow>(from, x).unwrap();
        recorder::write_rows(to, &rows, ALL_AXES).unwrap();
    }
}

/// Rewrites a CSV without the column `drop` (when the file has it).
fn without_column(drop: &str, from: &Path, to: &Path) {
    let mut r = csv::Reader::from_path(from).unwrap();
    let h = r.headers().unwrap().clone();
    let keep: Vec<usize> = (0..h.len()).filter(|&i| &h[i] != drop).collect();
    let mut w = csv::Writer::from_path(to).unwrap();
    w.write_record(keep.iter().map(|&i| &h[i])).unwrap();
    for rec in r.records() {
        let rec = rec.unwrap();
        w.write_record(keep.iter().map(|&i| &rec[i])).unwrap();
    }
    w.flush().unwrap();
}

#[test]
fn an_x_only_run_records_no_y_or_z_columns() {
    let dir = thesis_run("axes-x", &[]);
    for f in FILES {
        let h = header(&dir.join(f));
        assert!(h.iter().any(|c| c.ends_with("_x")), "{f}: {h:?}");
        let yz: Vec<&String> = h
            .iter()
            .filter(|c| c.ends_with("_y") || c.ends_with("_z"))
            .collect();
        assert!(yz.is_empty(), "{f} has {yz:?}");
    }
    assert!(header(&dir.join("user1.csv")).contains(&"F_x".to_string()));
}

#[test]
fn a_three_axis_run_keeps_all_three_axes() {
    let dir = thesis_run("axes-xyz", &["--axes", "xyz"]);
    for f in FILES {
        let h = header(&dir.join(f));
        for stem in if f == "server.csv" {
            ["V", "C1"]
        } else {
            ["C", "F"]
        } {
            for a in ["x", "y", "z"] {
                assert!(h.contains(&format!("{stem}_{a}")), "{f}: no {stem}_{a}");
            }
        }
    }
}

/// The older all-axes layout of the same run checks the same (replay holds, the
/// same verdict) and exports, its y and z columns left out; the new file exports.
#[test]
fn check_and_export_read_new_and_old_all_axes_files() {
    let dir = thesis_run("axes-old", &[]);
    let old = dir.join("old-layout");
    copy_run(&dir, &old, as_all_axes);
    assert!(header(&old.join("user1.csv")).contains(&"C_z".to_string()));
    let c = hapticnet(&["check"], &old);
    let t = text(&c);
    assert_eq!(c.status.code(), Some(0), "{t}");
    assert!(t.contains("replay: holds"), "{t}");
    let new: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("check.json")).unwrap()).unwrap();
    let was: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(old.join("check.json")).unwrap()).unwrap();
    for k in ["agree", "complete"] {
        assert_eq!(new[k], was[k], "{k}");
    }
    assert_eq!(new["observed"]["observed"], was["observed"]["observed"]);
    for d in [&dir, &old] {
        for fmt in ["mcap", "parquet"] {
            let o = hapticnet(&["export", "--format", fmt], d);
            assert!(o.status.success(), "{fmt} {}: {}", d.display(), text(&o));
            assert!(text(&o).contains("user1 500 rows"), "{}", text(&o));
        }
    }
    // The old file's y and z are not exported: the run has x only.
    let p = std::fs::read(old.join("user1.parquet")).unwrap();
    let needle = |s: &str| p.windows(s.len()).any(|w| w == s.as_bytes());
    assert!(
        needle("C_x") && !needle("C_z"),
        "the export kept an inactive axis"
    );
}

/// The negative answer: a recording without a column the run needs is refused by
/// `check` (incomplete, exit 4) and by `export`, each naming the column and file.
#[test]
fn a_file_without_a_needed_column_is_refused_naming_it() {
    let dir = thesis_run("axes-missing", &[]);
    let cut = dir.join("no-c-x");
    copy_run(&dir, &cut, |name, from, to| {
        if name == "user2.csv" {
            without_column("C_x", from, to)
        } else {
            std::fs::copy(from, to).map(|_| ()).unwrap()
        }
    });
    let c = hapticnet(&["check"], &cut);
    let t = text(&c);
    assert_eq!(c.status.code(), Some(4), "{t}");
    assert!(t.contains("`C_x`") && t.contains("user2.csv"), "{t}");
    let e = hapticnet(&["export", "--format", "parquet"], &cut);
    assert!(!e.status.success());
    let t = text(&e);
    assert!(t.contains("`C_x`") && t.contains("user2.csv"), "{t}");
    // A three-axis run needs y and z: its files cut to x only are refused.
    let xyz = thesis_run("axes-missing-xyz", &["--axes", "xyz"]);
    let cut = xyz.join("no-y");
    copy_run(&xyz, &cut, |name, from, to| {
        if name == "user1.csv" {
            without_column("R_y", from, to)
        } else {
            std::fs::copy(from, to).map(|_| ()).unwrap()
        }
    });
    let c = hapticnet(&["check"], &cut);
    let t = text(&c);
    assert_eq!(c.status.code(), Some(4), "{t}");
    assert!(t.contains("`R_y`") && t.contains("user1.csv"), "{t}");
}
