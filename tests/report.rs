//! `hapticnet report`: a self-contained HTML page for a run and for a sweep,
//! loaded in headless Chromium when it is installed (`.ci/run` installs Debian's
//! `chromium`); without it the browser step is skipped with a message.

mod common;
use common::{bin, run_ok, tmp};
use std::path::Path;

fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser"].into_iter().find(|c| {
        std::process::Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

/// Loads `html` headless and screenshots it; asserts a real image came out.
fn screenshot(html: &Path, png: &Path) {
    let Some(c) = chromium() else {
        eprintln!("SKIP browser check: no chromium on this machine (apt-get install chromium)");
        return;
    };
    let out = std::process::Command::new(c)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
        ])
        .arg("--window-size=1200,4200")
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("file://{}", html.display()))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let len = std::fs::metadata(png).map(|m| m.len()).unwrap_or(0);
    assert!(
        len > 20_000,
        "screenshot of {} is only {len} bytes",
        html.display()
    );
}

fn no_external_resources(html: &str) {
    // XML namespaces (xmlns="http://www.w3.org/...") are names, not resources.
    for bad in [
        "<script",
        "<link",
        "src=\"",
        "href=\"http",
        "url(http",
        "@import",
    ] {
        assert!(
            !html.contains(bad),
            "report must be self-contained: found {bad}"
        );
    }
}

#[test]
fn run_report_is_self_contained_and_renders() {
    let dir = tmp("report-run");
    // A lossy netem uplink (lockstep retransmits, so the run still agrees) so that
    // the impairment section has specs and measured statistics to show.
    run_ok(
        &[
            "run",
            "--preset",
            "thesis",
            "--duration",
            "3",
            "--netem-up",
            "loss 5%",
        ],
        &dir,
    );
    let out = std::process::Command::new(bin())
        .arg("report")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    no_external_resources(&html);
    for section in [
        "Check verdict",
        "Force and velocity of both users",
        "Effective delay",
        "Lateness",
        "Predicted closed-loop poles",
        "Stability map with this run marked",
        "replay: holds",
        // Issue #16's delay-study sections.
        "Stop reason",
        "The server ended the session: ",
        "user 1 proxy: up received=",
        "Network impairment",
        "uplink &quot;loss 5%&quot;",
        "user 1 measured uplink: ",
        "Ages of the remote velocity and of the VE force over time",
        "Passivity-observer energy",
        "Prediction at the realized delays",
    ] {
        assert!(html.contains(section), "report lacks {section}");
    }
    assert!(html.matches("<svg").count() >= 7);
    // The realized loop: velocities 1 tick old, as predicted.
    assert!(
        html.contains("realized (most common remote-velocity age per user [Some(1), Some(1)])"),
        "{html}"
    );
    // `report --table` gathers this run and a directory that is not one.
    let table = dir.join("table.html");
    let out = std::process::Command::new(bin())
        .args(["report", "--table"])
        .arg(&dir)
        .arg(dir.join("server"))
        .arg("--out")
        .arg(&table)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let t = std::fs::read_to_string(&table).unwrap();
    no_external_resources(&t);
    assert!(t.contains("agree") || t.contains("undecided"), "{t}");
    assert!(t.contains("not a run directory"), "{t}");
    assert_eq!(t.matches("<tr>").count(), 3, "header and two rows: {t}");
    // Without --table, two directories are refused.
    let out = std::process::Command::new(bin())
        .arg("report")
        .arg(&dir)
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    screenshot(&dir.join("report.html"), &dir.join("report.png"));
}

#[test]
fn sweep_report_and_bad_directory() {
    let dir = tmp("report-sweep");
    run_ok(
        &[
            "sweep",
            "--k",
            "30",
            "--ke",
            "1",
            "--be",
            "12.6,13.4",
            "--delay",
            "2",
            "--duration",
            "30",
        ],
        &dir,
    );
    let out = std::process::Command::new(bin())
        .arg("report")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    no_external_resources(&html);
    assert!(html.contains("confusion matrix") && html.contains("<table>"));
    // Every run is linked, and the varied axis has its column.
    assert!(
        html.contains("<a href=\"runs/0000/check.json\">0</a>"),
        "{html}"
    );
    assert!(
        html.contains("<a href=\"runs/0001/check.json\">1</a>"),
        "{html}"
    );
    assert!(html.contains("<th>be</th>") && html.contains("<th>misses</th>"));
    screenshot(&dir.join("report.html"), &dir.join("report.png"));
    let empty = tmp("report-empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = std::process::Command::new(bin())
        .arg("report")
        .arg(&empty)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("neither a run directory"));
}
