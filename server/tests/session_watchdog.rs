//! The server-side watchdog, sans-IO: in real time, once user 2 has been silent for
//! `watchdog_ticks` VE ticks, user 1's downlinks are withheld and the rows flagged;
//! when user 2 catches up, downlinks resume. In lockstep nothing changes.

use protocol::{Axes, HumanForceProfile, Message, SessionConfig, SlotRequest, TimingMode, Uplink};
use server::session::{Outgoing, Session};
use sim::netloop::record::FLAG_WATCHDOG;
use std::net::SocketAddr;

fn session(timing: TimingMode) -> Session {
    let wire = SessionConfig {
        scheme: Default::default(),
        plant: "thesis-x".into(),
        period_s: 0.001,
        delay_ticks: 1,
        ke: 1.0,
        be: 17.0,
        k: 10.0,
        b: 0.0,
        ks: 1.0,
        axes: Axes::X,
        timing,
        duration_ticks: 1000,
        profiles: [
            HumanForceProfile::step(1.0, 0),
            HumanForceProfile::step(-1.0, 0),
        ],
        jitter: protocol::JitterSpec::NONE,
    };
    let cfg = protocol::convert::to_loop_config_server(&wire).unwrap();
    let mut s = Session::new(1, wire, cfg, 10_000);
    s.set_watchdog_ticks(10);
    s
}

fn a(port: u16) -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], port))
}

fn downlinks_to(out: &[Outgoing], to: SocketAddr) -> usize {
    out.iter()
        .filter(|o| o.to == to && matches!(o.packet.message, Message::Downlink(_)))
        .count()
}

#[test]
fn silent_peer_withholds_the_other_users_downlinks_then_resumes() {
    let mut s = session(TimingMode::Realtime);
    let mut out = Vec::new();
    let mut rows = Vec::new();
    s.on_join(a(1), SlotRequest::One, 0, 0, &mut out).unwrap();
    s.on_join(a(2), SlotRequest::Two, 0, 0, &mut out).unwrap();
    out.clear();
    let up = Uplink::default();
    let one = protocol::Slot::One;
    let two = protocol::Slot::Two;
    s.on_uplink(two, 0, &up, 0, &mut out, &mut rows);
    for n in 0..40 {
        s.on_uplink(one, n, &up, 0, &mut out, &mut rows);
    }
    // VE ticks 0..=38 ran (user 1 ahead); user 2's newest is tick 0, so from VE tick
    // 10 on user 2 is silent: user 1 got downlinks for ticks 0..=9 only.
    assert_eq!(downlinks_to(&out, a(1)), 10);
    assert!(rows.iter().take(10).all(|r| r.flags & FLAG_WATCHDOG == 0));
    assert!(rows.iter().skip(10).all(|r| r.flags & FLAG_WATCHDOG != 0));
    assert_eq!(s.watchdog_transitions(), 1);
    out.clear();
    rows.clear();
    // User 2 catches up: downlinks to user 1 resume.
    for n in 1..=40 {
        s.on_uplink(two, n, &up, 0, &mut out, &mut rows);
    }
    s.on_uplink(one, 40, &up, 0, &mut out, &mut rows);
    assert!(downlinks_to(&out, a(1)) >= 1);
    assert_eq!(s.watchdog_transitions(), 2);
    assert!(rows.last().is_some_and(|r| r.flags & FLAG_WATCHDOG == 0));
}

#[test]
fn lockstep_never_degrades() {
    let mut s = session(TimingMode::Lockstep);
    let mut out = Vec::new();
    let mut rows = Vec::new();
    s.on_join(a(1), SlotRequest::One, 0, 0, &mut out).unwrap();
    s.on_join(a(2), SlotRequest::Two, 0, 0, &mut out).unwrap();
    let up = Uplink::default();
    for n in 0..100 {
        s.on_uplink(protocol::Slot::One, n, &up, 0, &mut out, &mut rows);
        s.on_uplink(protocol::Slot::Two, n, &up, 0, &mut out, &mut rows);
    }
    assert_eq!(rows.len(), 100);
    assert!(rows.iter().all(|r| r.flags & FLAG_WATCHDOG == 0));
    assert_eq!(s.watchdog_transitions(), 0);
}

#[test]
fn a_silent_users_y_is_held_then_faded_at_the_step_bound_and_flagged() {
    use sim::netloop::record::{FLAG_Y1_STALE, FLAG_Y2_STALE};
    let mut s = session(TimingMode::Realtime);
    let mut out = Vec::new();
    let mut rows = Vec::new();
    s.on_join(a(1), SlotRequest::One, 0, 0, &mut out).unwrap();
    s.on_join(a(2), SlotRequest::Two, 0, 0, &mut out).unwrap();
    out.clear();
    let up2 = Uplink {
        scheme: Default::default(),
        y: [3.0, 0.0, 0.0],
        ..Uplink::default()
    };
    s.on_uplink(protocol::Slot::Two, 0, &up2, 0, &mut out, &mut rows);
    for n in 0..200 {
        s.on_uplink(
            protocol::Slot::One,
            n,
            &Uplink::default(),
            0,
            &mut out,
            &mut rows,
        );
    }
    // Held (3 N) while user 2 is not yet silent, then faded: never more than 0.1 N
    // per tick, and at zero over the 40 ms default ramp (3 N / 40 ticks = 0.075 N per
    // tick, within the 0.1 N bound): the 40th faded tick is the first at zero.
    assert!(rows[..10]
        .iter()
        .all(|r| r.y2[0] == 3.0 && r.flags & FLAG_Y2_STALE == 0));
    assert!(rows[10..].iter().all(|r| r.flags & FLAG_Y2_STALE != 0));
    assert!(rows.iter().all(|r| r.flags & FLAG_Y1_STALE == 0));
    for w in rows.windows(2) {
        assert!((w[1].y2[0] - w[0].y2[0]).abs() <= 0.1 + 1e-12);
    }
    let zero_at = rows.iter().position(|r| r.y2[0] == 0.0).unwrap();
    assert_eq!(zero_at, 10 + 39);
    // Not a constant: while user 2 is silent the VE is not driven by its last Y.
    assert!(rows.last().unwrap().y2[0] == 0.0);
    // Nor by user 1's: the VE is held (V and C_1 = k·V fixed) from the first silent
    // tick, where before it had been integrating Y_1 − Y_2 = −3 N every tick.
    assert_ne!(rows[9].v, rows[8].v);
    for r in &rows[10..] {
        assert_eq!(r.v, rows[9].v);
        assert_eq!(r.c1[0], 10.0 * r.v[0]);
    }
    // The silent user itself gets no downlinks either (its socket would fill up).
    assert_eq!(downlinks_to(&out, a(2)), 10);
}

#[test]
fn the_peer_timeout_tells_both_users() {
    let mut s = session(TimingMode::Realtime);
    let mut out = Vec::new();
    let mut rows = Vec::new();
    s.on_join(a(1), SlotRequest::One, 0, 0, &mut out).unwrap();
    s.on_join(a(2), SlotRequest::Two, 0, 0, &mut out).unwrap();
    s.on_uplink(
        protocol::Slot::One,
        0,
        &Uplink::default(),
        0,
        &mut out,
        &mut rows,
    );
    out.clear();
    // Before the timeout: nobody is told anything.
    s.on_timer(5_000, &mut out);
    assert!(out.is_empty() && s.ended().is_none());
    s.heard(protocol::Slot::One, 20_000);
    s.on_timer(20_000, &mut out);
    let leaves: Vec<SocketAddr> = out
        .iter()
        .filter(|o| matches!(o.packet.message, Message::Leave(_)))
        .map(|o| o.to)
        .collect();
    assert_eq!(leaves, vec![a(1), a(2)]);
    assert!(s.ended().is_some());
}
