//! Issue #12: the device's capabilities travel in the Join, and the server refuses a
//! session coupling stiffer than a joining device's stable maximum (Reject
//! DeviceLimit), unless it hosts with `--allow-unstable`. Real server and clients on
//! 127.0.0.1:0; waits are hang guards, the assertions are on exit codes and output.
mod common;
use common::{bin, finish_client, spawn_client, spawn_server, stop_server, tmp};

use std::process::Command;

/// A client announcing `device` joins user 1's slot at `addr` and is refused
/// (DeviceLimit); its stderr.
fn refused(addr: &std::net::SocketAddr, out: &std::path::Path, device: &str) -> String {
    let mut c = spawn_client(
        addr,
        out,
        &["--user", "1", "--device", device, "--join-timeout", "3"],
    );
    let (code, err) = finish_client(&mut c);
    assert_eq!(code, Some(client::exit::REFUSED.into()), "{err}");
    assert!(err.contains("DeviceLimit"), "{err}");
    err
}

/// The server hosts `run`'s designed coupling (Ke = 1300 N/m at T = 1 ms). The
/// PHANToM model servoed at 25 Hz renders at most a few hundred N/m stably, so a
/// client announcing it is refused; the default device (1 kHz, ~1.4e5 N/m) is not.
#[test]
fn a_device_weaker_than_the_coupling_is_refused_and_the_default_device_is_not() {
    let out = tmp("device-caps-refused");
    let (mut server, addr) = spawn_server(
        &out.join("server"),
        &["--mode", "lockstep", "--duration", "0.2"],
    );
    let err = refused(&addr, &out.join("weak"), "phantom@25");
    assert!(
        err.contains("stiffer than the device's stable maximum"),
        "{err}"
    );
    // The same server takes two clients with the default device, and the run ends.
    let mut c1 = spawn_client(&addr, &out.join("u1"), &["--user", "1"]);
    let mut c2 = spawn_client(&addr, &out.join("u2"), &["--user", "2"]);
    let (code1, err1) = finish_client(&mut c1);
    let (code2, err2) = finish_client(&mut c2);
    let log = stop_server(&mut server);
    assert_eq!(code1, Some(0), "{err1}");
    assert_eq!(code2, Some(0), "{err2}");
    assert!(log.contains("reject: device limit"), "{log}");
    let _ = std::fs::remove_dir_all(&out);
}

/// The wave scheme's sender-end force is a damper b on the device alone, so a wave
/// session's b (here the default, the coupling's be = 33 N·s/m) is held against the
/// device's stable one-port damping. The PHANToM model servoed at 200 Hz takes
/// Ke = 1300 N/m (its stiffness limit is ~8400 N/m) but damps stably only up to
/// ~21 N·s/m: refused, naming the wave impedance. At 500 Hz (~46 N·s/m) it is taken,
/// and the session runs.
#[test]
fn a_wave_impedance_above_the_devices_damping_is_refused() {
    let out = tmp("device-caps-wave");
    let (mut server, addr) = spawn_server(
        &out.join("server"),
        &[
            "--mode",
            "lockstep",
            "--duration",
            "0.2",
            "--scheme",
            "wave",
        ],
    );
    let err = refused(&addr, &out.join("weak"), "phantom@200");
    assert!(err.contains("wave impedance b = 33"), "{err}");
    let mut c1 = spawn_client(
        &addr,
        &out.join("u1"),
        &["--user", "1", "--device", "phantom@500"],
    );
    let mut c2 = spawn_client(&addr, &out.join("u2"), &["--user", "2"]);
    let (code1, err1) = finish_client(&mut c1);
    let (code2, err2) = finish_client(&mut c2);
    stop_server(&mut server);
    assert_eq!(code1, Some(0), "{err1}");
    assert_eq!(code2, Some(0), "{err2}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn allow_unstable_hosts_the_coupling_for_the_weak_device() {
    let out = tmp("device-caps-allowed");
    let (mut server, addr) = spawn_server(
        &out.join("server"),
        &[
            "--mode",
            "lockstep",
            "--duration",
            "0.2",
            "--allow-unstable",
        ],
    );
    let mut c1 = spawn_client(
        &addr,
        &out.join("u1"),
        &["--user", "1", "--device", "phantom@25"],
    );
    let mut c2 = spawn_client(&addr, &out.join("u2"), &["--user", "2"]);
    let (code1, err1) = finish_client(&mut c1);
    let (code2, err2) = finish_client(&mut c2);
    stop_server(&mut server);
    assert_eq!(code1, Some(0), "{err1}");
    assert_eq!(code2, Some(0), "{err2}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_bad_device_name_is_a_clear_error() {
    let out = tmp("device-caps-bad");
    let st = Command::new(bin())
        .args([
            "client",
            "--server",
            "127.0.0.1:9",
            "--device",
            "phantom@0",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2), "{st:?}");
    assert!(String::from_utf8_lossy(&st.stderr).contains("HZ must be a number"));
    let _ = std::fs::remove_dir_all(&out);
}
