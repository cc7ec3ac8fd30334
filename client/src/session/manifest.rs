//! The run's `manifest.json`: config, watchdog, mode, version, start time, host.

use super::*;

/// Writes `<out>/manifest.json` before the first tick.
pub(super) fn write_manifest(
    opts: &ClientOptions,
    cfg: &LoopConfig,
    wire: &SessionConfig,
    watchdog: &WatchdogConfig,
) -> Result<(), ClientError> {
    std::fs::create_dir_all(&opts.out)?;
    let m = serde_json::json!({
        "config": cfg,
        "watchdog": watchdog,
        "mode": if wire.timing == TimingMode::Realtime { "realtime" } else { "lockstep" },
        "duration_ticks": wire.duration_ticks,
        "software_version": env!("CARGO_PKG_VERSION"),
        // Nothing in a run is random yet (impairment seeds come with netem).
        "seed": serde_json::Value::Null,
        "start_time_unix_s": std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0),
        "host": std::fs::read_to_string("/etc/hostname").unwrap_or_default().trim(),
        "server": opts.server.to_string(),
    });
    let path = opts.out.join("manifest.json");
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap_or_default())?;
    Ok(())
}
