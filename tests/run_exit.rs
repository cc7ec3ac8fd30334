//! `run`'s exit codes scripts can use (issue #16): a refused config (8), a peer
//! timeout (7) and a safety stop (6, `tests/networked.rs`,
//! `lockstep_unstable_k30_d2_diverges_safely_and_agrees`) each have their own, distinct
//! from an agreement (0) and from an incomplete run of another kind (4).

mod common;
use common::{bin, tmp, wait_exit, Proc};
use std::process::{Command, Stdio};

#[test]
fn a_refused_config_exits_8_and_a_stable_one_does_not() {
    let dir = tmp("exit-refused");
    // run's design point (k = 10, Ke = 1300, be = 33, T = 1 ms) has a 22-tick delay
    // margin: at d = 23 it is predicted unstable and, without --allow-unstable,
    // refused before anything runs.
    let point = ["run", "--mode", "lockstep", "--ke", "1300", "--be", "33"];
    let out = Command::new(bin())
        .args(point)
        .args(["--delay", "23", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(8));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("refused: "), "{err}");
    assert!(!dir.join("user1.csv").exists(), "nothing may run");
    // The same coupling at d = 1 is stable: it runs and agrees (exit 0).
    let ok = tmp("exit-ok");
    let out = Command::new(bin())
        .args(point)
        .args(["--delay", "1", "--duration", "1", "--out"])
        .arg(&ok)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    for d in [dir, ok] {
        let _ = std::fs::remove_dir_all(&d);
    }
}

#[test]
fn a_peer_timeout_exits_7() {
    let dir = tmp("exit-timeout");
    std::fs::create_dir_all(&dir).unwrap();
    // A long lockstep run; client 2 is stopped (SIGSTOP) for 3 s, longer than the
    // server's 1 s peer timeout, then continued.
    let mut r = Proc(
        Command::new(bin())
            .args(["run", "--preset", "thesis", "--duration", "600", "--out"])
            .arg(dir.join("run"))
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(dir.join("run.txt")).unwrap())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let u1 = dir.join("run").join("user1.csv");
    let limit = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while std::fs::read_to_string(&u1).map_or(0, |t| t.lines().count()) < 300 {
        assert!(std::time::Instant::now() < limit, "run never started");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let pid = r.0.id();
    let children = std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children")).unwrap();
    let client2 = children
        .split_whitespace()
        .find(|c| {
            std::fs::read(format!("/proc/{c}/cmdline")).is_ok_and(|b| {
                let args: Vec<&[u8]> = b.split(|&x| x == 0).collect();
                args.get(1) == Some(&b"client".as_slice())
                    && args.windows(2).any(|w| w[0] == b"--user" && w[1] == b"2")
            })
        })
        .expect("run's client 2")
        .parse::<i32>()
        .unwrap();
    // SAFETY: kill(2) on a process our own child spawned.
    unsafe { libc::kill(client2, libc::SIGSTOP) };
    std::thread::sleep(std::time::Duration::from_secs(3));
    // SAFETY: as above.
    unsafe { libc::kill(client2, libc::SIGCONT) };
    let st = wait_exit(&mut r.0, 120).expect("run did not end after the peer timeout");
    let text = std::fs::read_to_string(dir.join("run.txt")).unwrap();
    assert_eq!(st.code(), Some(7), "{text}");
    assert!(text.contains("peer timeout"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
