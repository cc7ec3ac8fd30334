//! The per-tick loop on its own thread: steps 1-3 and 6, the force watchdog, the
//! safety stops and the recording.

use super::*;
use protocol::SchemeData;
use sim::netloop::scheme::tdpa::{tdpa_commit, tdpa_control, TdpaCommand, TdpaPort};
use sim::netloop::scheme::wave::{wave_return, wave_send};
use sim::netloop::scheme::wave_drift::{WaveEnd, WaveIntegrals, WaveSample};
use sim::netloop::scheme::Scheme;

/// What the network task hands the tick loop.
pub(super) struct LoopParams {
    pub(super) cfg: LoopConfig,
    pub(super) user_index: usize,
    pub(super) duration: u64,
    pub(super) realtime: bool,
    pub(super) paced: bool,
    pub(super) data_timeout: Duration,
    pub(super) rt_priority: Option<i32>,
    pub(super) pin_core: Option<usize>,
    /// Wall-clock instant of tick 0 (both clients: Start arrival + START_DELAY).
    pub(super) origin: Instant,
    /// Force watchdog settings, ticks.
    pub(super) watchdog: WatchdogConfig,
    /// The device's velocity limit on any axis, m/s (its safety wrapper latches zero
    /// force above it and the session stops).
    pub(super) velocity_limit_m_s: f64,
    /// The wrapper's impulse limit and ramp on enable (none by default).
    pub(super) shaping: sim::device::safety::ShapingLimits,
    /// Safety stop when the passivity observer falls below minus this, J.
    pub(super) po_threshold_j: Option<f64>,
    /// Real time: the server is gone after this long without a datagram from it.
    pub(super) server_timeout: Duration,
}

/// Ticks run, how the run ended (text and kind), the loop's lateness, and the
/// watchdog's transitions.
type LoopOut = Result<(u64, String, EndKind, LatenessStats, u64), ClientError>;

/// The loop thread: one tick per deadline (real time) or per arrived force
/// (lockstep), recording every row, until the run's end or a stop.
pub(super) fn run_loop(
    p: LoopParams,
    rx: Receiver<NetEvent>,
    tx: tokio::sync::mpsc::Sender<(u64, Message)>,
    sink: recorder::RowSink<UserRow>,
) -> LoopOut {
    let cfg = &p.cfg;
    let i = p.user_index;
    let t = cfg.period_s;
    let period = Duration::from_secs_f64(t);
    // The device's velocity limit is its safety wrapper's: above it the force is
    // latched at zero and the monitor below stops the session.
    // With --impulse-limit or --enable-ramp-ms the wrapper shapes the force at the
    // motors too (recorded as the applied F): a lockstep run then no longer equals
    // `simulate`, whose device has neither (docs/devices.md).
    let limits = SafetyLimits {
        max_velocity_m_s: Some(p.velocity_limit_m_s),
        ..SafetyLimits::for_loop(cfg.period_s, cfg.force_limit_n)
    }
    .with_shaping(p.shaping);
    let mut me =
        UserSide::with_limits(cfg, i, limits).map_err(|e| ClientError::Config(e.to_string()))?;
    let mut stats = LatenessStats::for_period(period);
    let mut pacer = p.paced.then(|| {
        Pacer::new(PacerConfig {
            period,
            realtime_priority: p.rt_priority,
            pin_core: p.pin_core,
            origin: Some(p.origin),
            ..PacerConfig::with_period(period)
        })
    });
    let mut inbox = Inbox::new();
    let mut watchdog = ForceWatchdog::new(p.watchdog);
    // The decisions (stall, freshness, liveness) are the sans-IO core's; this thread
    // reads the clock for it, µs since the loop began.
    let epoch = Instant::now();
    let now_us = || u64::try_from(epoch.elapsed().as_micros()).unwrap_or(u64::MAX);
    let mut core = ClientCore::new(
        CoreConfig {
            realtime: p.realtime,
            trip_us: p.watchdog.trip_ticks.saturating_mul(period_us(period)),
            trip_ticks: p.watchdog.trip_ticks,
            server_timeout_us: u64::try_from(p.server_timeout.as_micros()).unwrap_or(u64::MAX),
            rebase_on_gap: !matches!(cfg.scheme, Scheme::Wave { .. }),
        },
        // The run begins at tick 0's deadline (Start + 50 ms), not when this thread
        // started: data are not "missing" before it.
        u64::try_from(p.origin.saturating_duration_since(epoch).as_micros()).unwrap_or(0),
    );
    // What the last run tick used, for the rows of skipped ticks.
    let mut last_used = (None, None, [0.0; 3]);
    // TDPA's port energies and α bound (None for the other schemes).
    let mut tdpa = match cfg.scheme {
        Scheme::Tdpa { .. } => cfg.scheme.tdpa_params().map(|p| (TdpaPort::default(), p)),
        _ => None,
    };
    // The wave scheme takes each sample's waves at most once (zero otherwise) and
    // corrects the drift that misses leave (`sim::netloop::scheme::wave_drift`); it
    // sends the running integrals of its own waves with them.
    let mut wave_end = WaveEnd::default();
    let mut wave_ints = WaveIntegrals::default();
    let mut wave_drift = ([0.0; 3], [0.0; 3]);
    let mut guard = crate::core::safety::SafetyMonitor::new(SAFETY_CLAMP_TICKS, p.po_threshold_j);
    // The delay this user runs at (the playout delay behind a buffer): a sample of
    // another age is flagged as held.
    let nominal = cfg.effective_delays()[i];
    let mut served: Option<u64> = None;
    let mut retransmits = 0u64;
    let playout = match cfg.jitter.map(|j| j.policy) {
        Some(JitterPolicy::Playout { delay_ticks }) if p.realtime => Some(delay_ticks as u64),
        _ => None,
    };
    let period_ns = u64::try_from(period.as_nanos()).unwrap_or(u64::MAX);
    // A real-time tick waits for its force until 70 % of the period has passed.
    let wait_budget = period.mul_f64(0.7);
    let mut kind = EndKind::EndedEarly;
    let mut end = format!("done: {} ticks", p.duration);
    let mut n = 0u64;
    while n < p.duration {
        let mut late_us = 0.0;
        let mut flags = 0u32;
        let mut budget_end = None;
        let mut resync = false;
        if let Some(pc) = pacer.as_mut() {
            // Tick n belongs to wall-clock deadline origin + n·T. After a stall the
            // pacer skips to the next boundary; the ticks owed in between run back to
            // back (catch-up) when the stall was shorter than the watchdog trip time,
            // so the tick number keeps matching the wall clock and the other client.
            // After a longer one the core resynchronises: the owed ticks are recorded
            // as skipped (the device held its force) and the due tick runs next.
            if served.is_none_or(|i| n > i) {
                let tt = pc.wait_next();
                stats.record_tick(&tt);
                served = Some(tt.deadline_index);
                if tt.missed || tt.skipped > 0 {
                    flags |= FLAG_DEADLINE_MISSED;
                }
                if let Plan::Resync { to } = core.plan(n, tt.deadline_index, now_us()) {
                    let to = to.min(p.duration);
                    for k in n..to {
                        let dl = p.origin + Duration::from_nanos(period_ns.saturating_mul(k));
                        let late = Instant::now().saturating_duration_since(dl);
                        let held = watchdog.output();
                        sink.push(skipped_row(&mut me, cfg, k, held, last_used, late));
                    }
                    tracing::warn!(
                        "user {}: stalled for ticks {n}..{to}: resynchronised to tick {to} (owed ticks skipped, force held, then returned at the step bound)",
                        i + 1
                    );
                    n = to;
                    resync = true;
                    if n >= p.duration {
                        break;
                    }
                }
            }
            let deadline = p.origin + Duration::from_nanos(period_ns.saturating_mul(n));
            let late = Instant::now().saturating_duration_since(deadline);
            late_us = late.as_secs_f64() * 1e6;
            if late > period / 2 {
                flags |= FLAG_DEADLINE_MISSED;
            }
            budget_end = Some(deadline + wait_budget);
        }
        // Take whatever arrived since the last tick.
        let mut stop = None;
        inbox.release(n);
        while let Ok(ev) = rx.try_recv() {
            core.heard(now_us());
            if let Some(s) = inbox.apply(ev, n) {
                stop = Some(s);
            }
        }
        if let Some((why, s)) = stop {
            end = s;
            kind = end_kind_of(why);
            break;
        }
        if let Some(ms) = core.server_silent(now_us()) {
            end = format!(
                "server silent for {ms} ms at tick {n} (timeout {:?})",
                p.server_timeout
            );
            let _ = tx.try_send((n, leave(LeaveReason::Timeout, "server silent")));
            break;
        }
        let x = me.velocity();
        // Real time with a playout policy: the client's buffer picks X_j[n − D]. In
        // lockstep the server's relay already models arrival and buffer.
        let (xj, sj, used_xj_tick) = match playout {
            Some(dp) => {
                let (xj, sj, t, late) = inbox.playout(n, dp);
                if late {
                    flags |= FLAG_PLAYOUT_LATE;
                }
                (xj, sj, t)
            }
            None => (inbox.xj, inbox.schemej, inbox.xj_tick),
        };
        if used_xj_tick != n.checked_sub(nominal as u64) {
            flags |= FLAG_XJ_HELD;
        }
        // After a stale tick the coupling holds instead of integrating against the
        // stopped partner (the core's decision, recorded for the replay).
        let held = core.hold_coupling();
        if held {
            flags |= FLAG_COUPLING_HELD;
        }
        // Steps 2-3 through the scheme (`sim::netloop::scheme`, the same functions the
        // offline loop and the replay run): the waves and E_in go up with X.
        let (o, y, up_scheme, reflected) = match cfg.scheme {
            Scheme::Wave { b_ns_per_m: b } => {
                let arrived = WaveSample {
                    u: sj.wave_u,
                    v: sj.wave_v,
                    u_int: sj.wave_u_int,
                    v_int: sj.wave_v_int,
                };
                let a = wave_end.take(t, used_xj_tick, &arrived);
                if a.zeroed {
                    flags |= FLAG_WAVE_ZERO;
                }
                wave_drift = (a.du, a.dv);
                let (wu, wv) = (a.u, a.v);
                let (u, f) = wave_send(b, x, wv);
                let (o, y, v) = if held {
                    let (o, y) = me.hold_coupling();
                    (o, y, wave_return(b, wu, y))
                } else {
                    let r = me.couple_wave(cfg, b, x, wu);
                    (r.o, r.y, r.v)
                };
                let sent = wave_ints.send(t, u, v);
                let s = SchemeData {
                    wave_u: u,
                    wave_v: v,
                    wave_u_int: sent.u_int,
                    wave_v_int: sent.v_int,
                    e_in_j: 0.0,
                };
                (o, y, s, Some(f))
            }
            _ => {
                let (o, y) = if held {
                    me.hold_coupling()
                } else {
                    me.couple(cfg, x, xj)
                };
                let s = SchemeData {
                    e_in_j: tdpa.as_ref().map_or(0.0, |(p, _)| p.e_in_j),
                    ..SchemeData::default()
                };
                (o, y, s, None)
            }
        };
        let up = Uplink {
            x,
            y,
            scheme: up_scheme,
            flags: 0,
        };
        let _ = tx.try_send((n, Message::Uplink(up)));
        // Wait for this tick's VE force. In lockstep a lost datagram would stall the
        // run: the uplink is sent again every RETRANSMIT until the force arrives
        // (the server answers a repeat with the same downlink), up to data_timeout.
        let give_up = Instant::now() + p.data_timeout;
        while inbox.c_tick != Some(n) {
            let wait = match budget_end {
                Some(b) if p.realtime => match b.checked_duration_since(Instant::now()) {
                    Some(w) => w,
                    None => break,
                },
                _ => match give_up.checked_duration_since(Instant::now()) {
                    Some(left) => left.min(RETRANSMIT),
                    None => Duration::ZERO,
                },
            };
            match rx.recv_timeout(wait) {
                Ok(ev) => {
                    core.heard(now_us());
                    if let Some(s) = inbox.apply(ev, n) {
                        stop = Some(s);
                        break;
                    }
                }
                Err(RecvTimeoutError::Timeout) if p.realtime => break,
                Err(RecvTimeoutError::Timeout) if Instant::now() < give_up => {
                    retransmits += 1;
                    let _ = tx.try_send((n, Message::Uplink(up)));
                }
                Err(RecvTimeoutError::Timeout) => {
                    let _ = tx.try_send((n, leave(LeaveReason::Timeout, "server silent")));
                    drop(tx);
                    return Err(ClientError::ServerSilent(p.data_timeout, n));
                }
                Err(RecvTimeoutError::Disconnected) => {
                    stop = Some((LeaveReason::Error, "network task ended".into()));
                    break;
                }
            }
        }
        if let Some((why, s)) = stop {
            end = s;
            kind = end_kind_of(why);
            break;
        }
        if inbox.c_tick != Some(n) {
            flags |= FLAG_C_HELD;
        }
        let c = inbox.c;
        // The force limiter: when the freshest VE force is older than the trip time
        // (wall clock in real time) the applied force ramps to zero (bit-exact
        // pass-through otherwise); after a resync it returns from the held force. The
        // decisions are recorded, and the replay runs the same.
        let fresh = core.freshness(n, inbox.c_tick, now_us());
        let stale = fresh.stale;
        if stale {
            flags |= FLAG_STALE;
        }
        if resync {
            flags |= FLAG_RESYNC;
            watchdog.resync();
        } else if fresh.rebase {
            flags |= FLAG_RESYNC;
            watchdog.rebase();
        }
        // The scheme's whole command first (TDPA's damper on C, or C plus the wave
        // channel's sender-end force, added in the offline loop's order), then the
        // watchdog on that total: its trip, fade and step bound hold for every force
        // the scheme commands, not only for C. While it has never tripped it passes
        // the total through bit for bit (lockstep equals `simulate`).
        let pc = match tdpa.as_ref() {
            Some((port, (am, step))) => tdpa_control(port, t, *am, *step, sj.e_in_j, c, x),
            None => TdpaCommand {
                force_n: c,
                ..TdpaCommand::default()
            },
        };
        let (cmd, alpha) = (pc.force_n, pc.alpha_ns_per_m);
        let cmd = match reflected {
            Some(f) => [cmd[0] + f[0], cmd[1] + f[1], cmd[2] + f[2]],
            None => cmd,
        };
        let lim = watchdog.apply_stale(stale, cmd);
        if lim.degraded {
            flags |= FLAG_WATCHDOG;
        }
        if let Some(tr) = lim.transition {
            log_transition(i + 1, n, tr);
        }
        let force = lim.force;
        // TDPA books the energy of the force the device received (after the watchdog).
        let observer_j = match tdpa.as_mut() {
            Some((port, _)) => tdpa_commit(port, t, sj.e_in_j, force, pc.alpha_ns_per_m, x),
            None => 0.0,
        };
        let act = me.actuate(cfg, n, force);
        flags |= act.flags;
        let safety = guard.clamped(act.flags & FLAG_CLAMPED != 0);
        if safety {
            flags |= FLAG_SAFETY_STOP;
        }
        sink.push(UserRow {
            tick: n,
            t_s: n as f64 * t,
            r: act.r,
            x,
            o,
            y,
            c,
            xj_tick: used_xj_tick,
            c_tick: inbox.c_source_tick(),
            late_us,
            flags,
            po_energy_j: act.po_energy_j,
            f: act.force_n,
            alpha_ns_per_m: alpha,
            tdpa_w_j: observer_j,
            wave_du: wave_drift.0,
            wave_dv: wave_drift.1,
        });
        last_used = (used_xj_tick, inbox.c_source_tick(), c);
        n += 1;
        // Further safety layers: a device fault (the wrapper's velocity limit latched
        // zero force from the next tick, which is therefore not run) and the
        // passivity observer (decided in `core::safety`).
        if let Some(why) = guard.verdict(act.fault, act.po_energy_j, safety) {
            end = why.text(n - 1);
            let _ = tx.try_send((n, leave(LeaveReason::SafetyStop, end.clone())));
            kind = EndKind::SafetyStop;
            break;
        }
    }
    if n >= p.duration {
        let _ = tx.try_send((n, leave(LeaveReason::Done, end.clone())));
        kind = EndKind::Done;
    }
    drop(tx);
    if retransmits > 0 {
        end.push_str(&format!(
            " ({retransmits} lockstep uplinks sent again after a loss)"
        ));
    }
    Ok((n, end, kind, stats, watchdog.transitions()))
}

/// How a run ended by the server's Leave with reason `why`: the partner's safety stop
/// is the session's safety stop; anything else ended it early.
fn end_kind_of(why: LeaveReason) -> EndKind {
    match why {
        LeaveReason::SafetyStop => EndKind::SafetyStop,
        _ => EndKind::EndedEarly,
    }
}

/// The period in whole µs (at least 1).
fn period_us(period: Duration) -> u64 {
    u64::try_from(period.as_micros()).unwrap_or(u64::MAX).max(1)
}

/// The row of tick `k`, which the client did not run (it resynchronised after a
/// stall): the device held the last applied force over it (zero-order hold, as the
/// amplifier holds its last command), the coupling did not run (its previous output
/// is recorded), nothing was sent. `last` is the last run tick's `xj_tick`, `c_tick`
/// and commanded force. The replay does the same for `FLAG_SKIPPED` rows.
fn skipped_row(
    me: &mut UserSide,
    cfg: &LoopConfig,
    k: u64,
    held_force: [f64; 3],
    last: (Option<u64>, Option<u64>, [f64; 3]),
    late: Duration,
) -> UserRow {
    let x = me.velocity();
    let act = me.actuate(cfg, k, held_force);
    let cs = *me.coupling_state();
    UserRow {
        tick: k,
        t_s: k as f64 * cfg.period_s,
        r: act.r,
        x,
        o: cs.o_prev,
        y: cs.y_prev,
        c: last.2,
        xj_tick: last.0,
        c_tick: last.1,
        late_us: late.as_secs_f64() * 1e6,
        flags: FLAG_SKIPPED | FLAG_DEADLINE_MISSED | act.flags,
        po_energy_j: act.po_energy_j,
        f: act.force_n,
        alpha_ns_per_m: 0.0,
        tdpa_w_j: 0.0,
        wave_du: [0.0; 3],
        wave_dv: [0.0; 3],
    }
}

/// Logs a watchdog state change (rare: not on the per-tick path).
#[cold]
fn log_transition(user: usize, n: u64, tr: Transition) {
    match tr {
        Transition::Tripped => tracing::warn!(
            "user {user}: no VE data: watchdog tripped at tick {n}, force ramping to zero (session degraded)"
        ),
        Transition::Resuming => {
            tracing::warn!("user {user}: VE data back at tick {n}, force returning at the step bound")
        }
        Transition::Recovered => {
            tracing::info!("user {user}: watchdog recovered at tick {n}, session no longer degraded")
        }
    }
}
