//! Deterministic fault testing (issue #6): a seeded swarm of short lockstep runs,
//! each through its own in-process netem fault mix (loss, Gilbert-Elliott
//! partitions, duplication, delay and jitter, per client and direction), drawn from
//! the seed by splitmix64. Per seed: no panic, the run ends by itself within the
//! hang bound, its replay holds, the force stays bounded and the clamp is flagged,
//! C_x is bit-identical to the loss-free run, and no process of the run survives.
//!
//! `HNET_SWARM_SEEDS=N` runs seeds 1..=N (default 50); `HNET_SWARM_SEED=S` runs
//! seed S only. The only timing bound is the hang bound.

mod common;
use common::{bin, column, tmp};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Run length, s (thesis preset: T = 0.01 s, so 100 ticks).
const DURATION: &str = "1";
/// A run that has not exited after this long is killed and fails.
const HANG_BOUND: Duration = Duration::from_secs(120);
/// Seeds run at a time.
const PARALLEL: usize = 2;

/// splitmix64 (Steele, Lea, Flood 2014).
struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform integer in `lo..=hi`.
    fn range(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.next() % (hi - lo + 1)
    }
    /// True with probability `num / den`.
    fn chance(&mut self, num: u64, den: u64) -> bool {
        self.next() % den < num
    }
}

/// A percentage given in tenths of a percent, e.g. 125 -> "12.5%".
fn pct(tenths: u64) -> String {
    format!("{}.{}%", tenths / 10, tenths % 10)
}

/// One direction's netem spec: loss (independent 0–30 % or a Gilbert-Elliott
/// partition model with long bad bursts), duplication 0–50 %, delay 0–3 ms with
/// optional jitter. Each part may be absent; an empty spec is a perfect link.
fn draw_link(r: &mut SplitMix) -> String {
    let mut parts = Vec::new();
    match r.range(0, 3) {
        0 => {}
        1 | 2 => parts.push(format!("loss {}", pct(r.range(0, 300)))),
        _ => {
            // Good -> bad p 1–5 %, bad -> good r 10–50 %; every packet lost in the
            // bad state (1-H = 100 %), none in the good state (1-K = 0 %).
            let p = r.range(10, 50);
            let rr = r.range(100, 500);
            parts.push(format!("loss gemodel {} {} 100% 0%", pct(p), pct(rr)));
        }
    }
    if r.chance(1, 2) {
        parts.push(format!("duplicate {}", pct(r.range(0, 500))));
    }
    if r.chance(2, 3) {
        let d = r.range(0, 3000);
        if d > 0 && r.chance(1, 2) {
            parts.push(format!("delay {d}us {}us", r.range(1, d.min(1000))));
        } else {
            parts.push(format!("delay {d}us"));
        }
    }
    parts.join(" ")
}

/// The four specs of a seed: user 1 up/down, user 2 up/down.
fn draw_mix(seed: u64) -> [String; 4] {
    let mut r = SplitMix(seed);
    [(); 4].map(|_| draw_link(&mut r))
}

fn describe(seed: u64, mix: &[String; 4]) -> String {
    format!(
        "seed {seed} (rerun: HNET_SWARM_SEED={seed}): up1 '{}' down1 '{}' up2 '{}' down2 '{}'",
        mix[0], mix[1], mix[2], mix[3]
    )
}

/// Pids of live `hapticnet` processes whose command line mentions `dir`.
fn survivors(dir: &Path) -> Vec<String> {
    let needle = dir.to_string_lossy().into_owned();
    let mut found = Vec::new();
    let Ok(rd) = std::fs::read_dir("/proc") else {
        return found;
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.bytes().all(|b| b.is_ascii_digit()) {
            continue;
        }
        let Ok(raw) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let cmd = String::from_utf8_lossy(&raw).into_owned();
        let args: Vec<&str> = cmd.split('\0').collect();
        // An argument naming the out dir or a path inside it (seed-1 is not seed-10).
        let ours = args
            .iter()
            .any(|a| *a == needle || a.starts_with(&format!("{needle}/")));
        if cmd.contains("hapticnet") && ours {
            found.push(format!("{name}: {}", args.join(" ")));
        }
    }
    found
}

/// Outcome of one `hapticnet run`: exit code (None: killed at the hang bound),
/// stdout, stderr.
struct RunOut {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn run(dir: &Path, netem: Option<(u64, &[String; 4])>) -> RunOut {
    std::fs::create_dir_all(dir).unwrap();
    let log = dir.with_extension("stdout");
    let err = dir.with_extension("stderr");
    let mut cmd = Command::new(bin());
    cmd.args(["run", "--preset", "thesis", "--duration", DURATION]);
    if let Some((seed, m)) = netem {
        for (flag, spec) in ["--netem-up", "--netem-down", "--netem-up2", "--netem-down2"]
            .iter()
            .zip(m)
        {
            cmd.arg(format!("{flag}={spec}"));
        }
        cmd.arg(format!("--netem-seed={seed}"));
    }
    let mut child = cmd
        .arg("--out")
        .arg(dir)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&log).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let code = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break Some(st.code().unwrap_or(-1));
        }
        if start.elapsed() > HANG_BOUND {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    RunOut {
        code,
        stdout: std::fs::read_to_string(&log).unwrap_or_default(),
        stderr: std::fs::read_to_string(&err).unwrap_or_default(),
    }
}

/// The recorded C_x of both users.
fn forces(dir: &Path) -> [Vec<f64>; 2] {
    [
        column(&dir.join("user1.csv"), "C_x"),
        column(&dir.join("user2.csv"), "C_x"),
    ]
}

/// Every invariant of one seed; `Err` names the first one broken.
fn check_seed(
    dir: &Path,
    seed: u64,
    mix: &[String; 4],
    clean: &[Vec<f64>; 2],
) -> Result<(), String> {
    let out = run(dir, Some((seed, mix)));
    let ctx = |what: &str| format!("{what}\nstdout:\n{}\nstderr:\n{}", out.stdout, out.stderr);
    // Processes: nothing of this run may survive it (a short grace for exits in flight).
    let t = Instant::now();
    let mut left = survivors(dir);
    while !left.is_empty() && t.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(100));
        left = survivors(dir);
    }
    if out.code.is_none() {
        return Err(ctx(&format!(
            "hang: not exited within {HANG_BOUND:?}, killed; survivors {left:?}"
        )));
    }
    if !left.is_empty() {
        return Err(ctx(&format!("leftover processes: {left:?}")));
    }
    if out.code == Some(101) || out.stderr.contains("panicked") {
        return Err(ctx(&format!("panic (exit {:?})", out.code)));
    }
    if out.code != Some(0) {
        return Err(ctx(&format!("exit status {:?}", out.code)));
    }
    if !out.stdout.contains("replay: holds") {
        return Err(ctx("replay does not hold"));
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let ks = m["config"]["ks"].as_f64().unwrap();
    let limit = m["config"]["force_limit_n"].as_f64().unwrap();
    let got = forces(dir);
    for (u, user) in ["user1.csv", "user2.csv"].iter().enumerate() {
        let p = dir.join(user);
        let r = column(&p, "R_x");
        let flags = column(&p, "flags");
        for (n, c) in got[u].iter().enumerate() {
            if !c.is_finite() || c.abs() >= 1e3 {
                return Err(ctx(&format!("{user} tick {n}: unbounded C_x = {c}")));
            }
            if (r[n] - c).abs() * ks > limit && (flags[n] as u32) & 1 == 0 {
                return Err(ctx(&format!(
                    "{user} tick {n}: |R - C|·Ks = {} > {limit} but clamp flag unset",
                    (r[n] - c).abs() * ks
                )));
            }
        }
        if got[u].len() != clean[u].len() {
            return Err(ctx(&format!(
                "{user}: {} ticks, loss-free run {}",
                got[u].len(),
                clean[u].len()
            )));
        }
        if let Some(n) = (0..got[u].len()).find(|&n| got[u][n].to_bits() != clean[u][n].to_bits()) {
            return Err(ctx(&format!(
                "{user} tick {n}: C_x {} differs from the loss-free run's {}",
                got[u][n], clean[u][n]
            )));
        }
    }
    Ok(())
}

fn seeds() -> Vec<u64> {
    if let Ok(s) = std::env::var("HNET_SWARM_SEED") {
        return vec![s.trim().parse().expect("HNET_SWARM_SEED: an integer")];
    }
    let n: u64 = std::env::var("HNET_SWARM_SEEDS")
        .map(|s| s.trim().parse().expect("HNET_SWARM_SEEDS: an integer"))
        .unwrap_or(50);
    (1..=n).collect()
}

#[test]
fn seeded_fault_swarm() {
    let root: PathBuf = tmp("swarm");
    let clean_dir = root.join("clean");
    let clean_out = run(&clean_dir, None);
    assert!(
        clean_out.code == Some(0) && clean_out.stdout.contains("replay: holds"),
        "loss-free run: {}\n{}",
        clean_out.stdout,
        clean_out.stderr
    );
    let clean = forces(&clean_dir);
    assert_eq!(clean[0].len(), 100);

    let seeds = seeds();
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..PARALLEL {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(&seed) = seeds.get(i) else { break };
                let mix = draw_mix(seed);
                let dir = root.join(format!("seed-{seed}"));
                match check_seed(&dir, seed, &mix, &clean) {
                    Ok(()) => {
                        let _ = std::fs::remove_dir_all(&dir);
                    }
                    Err(e) => {
                        let msg = format!("{}: {e}", describe(seed, &mix));
                        eprintln!("FAIL {msg}");
                        failures.lock().unwrap().push(msg);
                    }
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    eprintln!(
        "swarm: {} seeds in {:.1} s, {} failed",
        seeds.len(),
        start.elapsed().as_secs_f64(),
        failures.len()
    );
    assert!(
        failures.is_empty(),
        "{} of {} seeds failed:\n{}",
        failures.len(),
        seeds.len(),
        failures.join("\n\n")
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// The fault mixes are a pure function of the seed, and valid netem syntax.
#[test]
fn mixes_are_deterministic() {
    for seed in 1..=200 {
        let m = draw_mix(seed);
        assert_eq!(m, draw_mix(seed));
        for spec in &m {
            spec.parse::<netem::NetemConfig>()
                .unwrap_or_else(|e| panic!("seed {seed}: '{spec}': {e}"));
        }
    }
    assert_ne!(draw_mix(1), draw_mix(2));
}
