//! Issue #13, "Children die with run": `hapticnet run` on SIGINT, on SIGTERM and on
//! kill -9 of `run` itself leaves no server or client behind. With SIGINT/SIGTERM,
//! run forwards SIGTERM (the server still writes its `session.json`) and exits
//! non-zero; with kill -9 the children get SIGTERM from the kernel
//! (PR_SET_PDEATHSIG). Real processes; deadlines are hang guards only.
mod common;
use common::{bin, tmp, wait_exit, Proc};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// (pid, state) of every process whose parent is `ppid`.
fn children_of(ppid: u32) -> Vec<(u32, char)> {
    let mut v = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // pid (comm) state ppid ...: comm may hold spaces, so split after ')'.
        let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
            continue;
        };
        let f: Vec<&str> = rest.split_whitespace().collect();
        if f.get(1).and_then(|p| p.parse::<u32>().ok()) == Some(ppid) {
            v.push((pid, f[0].chars().next().unwrap_or('?')));
        }
    }
    v
}

/// Alive: the process exists and is not a zombie.
fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            s.rsplit_once(')')
                .map(|(_, r)| r.trim_start().starts_with(|c| c != 'Z' && c != 'X'))
        })
        .unwrap_or(false)
}

/// Starts a 60 s real-time `run` and waits (hang guard 60 s) until its server and
/// both clients run; returns run and their pids.
fn start_run(name: &str) -> (Proc, Vec<u32>, std::path::PathBuf) {
    let dir = tmp(name);
    let run = Proc(
        Command::new(bin())
            .args(["run", "--duration", "60", "--out"])
            .arg(&dir)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let limit = Instant::now() + Duration::from_secs(60);
    loop {
        let kids: Vec<u32> = children_of(run.0.id())
            .into_iter()
            .filter(|&(_, s)| s != 'Z')
            .map(|(p, _)| p)
            .collect();
        if kids.len() == 3 {
            return (run, kids, dir);
        }
        assert!(
            Instant::now() < limit,
            "run did not start 3 children: {kids:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Every pid in `kids` ends within the hang guard.
fn all_gone(kids: &[u32]) -> bool {
    let limit = Instant::now() + Duration::from_secs(30);
    while Instant::now() < limit {
        if kids.iter().all(|&p| !alive(p)) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

fn signal(pid: u32, sig: i32) {
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(pid as i32, sig) };
}

fn forwarded(sig: i32, name: &str) {
    let (mut run, kids, dir) = start_run(name);
    // Let the session start so that the server has a session to flush.
    let json_dir = dir.join("server");
    let limit = Instant::now() + Duration::from_secs(30);
    while !dir.join("user1.csv").exists() && Instant::now() < limit {
        std::thread::sleep(Duration::from_millis(50));
    }
    signal(run.0.id(), sig);
    let st = wait_exit(&mut run.0, 60).expect("run ends after the signal");
    assert!(!st.success(), "run exited 0 after signal {sig}");
    assert!(all_gone(&kids), "children left behind: {kids:?}");
    // The server got SIGTERM, not SIGKILL: it wrote session.json. (run removes
    // nothing on this path.)
    let json = json_dir.join("session-1").join("session.json");
    assert!(json.exists(), "{} missing", json.display());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigterm_of_run_stops_its_children() {
    forwarded(libc::SIGTERM, "orphans-term");
}

#[test]
fn sigint_of_run_stops_its_children() {
    forwarded(libc::SIGINT, "orphans-int");
}

#[test]
fn kill_9_of_run_takes_its_children_down() {
    let (mut run, kids, dir) = start_run("orphans-kill");
    signal(run.0.id(), libc::SIGKILL);
    let _ = run.0.wait();
    assert!(
        all_gone(&kids),
        "children outlived kill -9 of run: {kids:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
