//! Unit tests of the link model. Seeds are fixed; a failing assertion prints it.

use super::*;
use crate::config::{Distribution, NetemConfig};
use proptest::prelude::*;

const MS: u64 = 1_000_000;

fn cfg(s: &str) -> NetemConfig {
    NetemConfig::parse(s).unwrap_or_else(|e| panic!("{s}: {e}"))
}

fn link(s: &str, seed: u64) -> Link<Vec<u8>> {
    Link::new(cfg(s), seed)
}

/// Runs packets through `link`: payload = id as 8 bytes LE, arrival times
/// `arrivals`, polling at every deadline (so every packet leaves exactly when due).
fn run(l: &mut Link<Vec<u8>>, arrivals: &[u64]) -> Vec<Delivered<Vec<u8>>> {
    let mut out = Vec::new();
    for (i, &t) in arrivals.iter().enumerate() {
        drain_until(l, t, &mut out);
        l.enqueue(t, (i as u64).to_le_bytes().to_vec());
        drain_until(l, t, &mut out);
    }
    while let Some(d) = l.next_deadline() {
        out.push(l.poll(d).expect("due at its deadline"));
    }
    out
}

fn drain_until(l: &mut Link<Vec<u8>>, t: u64, out: &mut Vec<Delivered<Vec<u8>>>) {
    while let Some(d) = l.next_deadline().filter(|&d| d <= t) {
        out.push(l.poll(d).expect("due at its deadline"));
    }
}

/// Arrivals every `spacing_ns`, `n` of them.
fn periodic(n: usize, spacing_ns: u64) -> Vec<u64> {
    (0..n as u64).map(|i| i * spacing_ns).collect()
}

/// `count` successes out of `n` lies within `k` binomial standard deviations of `p`.
fn within_binomial(count: u64, n: u64, p: f64, k: f64) -> bool {
    let mean = n as f64 * p;
    let sd = (n as f64 * p * (1.0 - p)).sqrt();
    (count as f64 - mean).abs() <= k * sd
}

#[test]
fn perfect_link_is_transparent_and_immediate() {
    let mut l = link("", 1);
    let out = run(&mut l, &periodic(100, MS));
    assert_eq!(out.len(), 100);
    for (i, d) in out.iter().enumerate() {
        assert_eq!(d.id, i as u64);
        assert_eq!(d.due_ns, d.arrival_ns);
        assert_eq!(d.packet, (i as u64).to_le_bytes());
    }
    assert_eq!(
        l.drain_events().count(),
        0,
        "nothing impaired, nothing logged"
    );
}

#[test]
fn constant_delay_is_exact_and_never_early() {
    let mut l = link("delay 10ms", 1);
    l.enqueue(5 * MS, vec![1]);
    assert_eq!(l.next_deadline(), Some(15 * MS));
    assert!(l.poll(15 * MS - 1).is_none(), "not before it is due");
    let d = l.poll(15 * MS).unwrap();
    assert_eq!((d.arrival_ns, d.due_ns), (5 * MS, 15 * MS));
    // hdrhistogram keeps 3 significant digits.
    let p50 = l.stats().delay_quantile_ns(0.5);
    assert!(p50.abs_diff(10 * MS) <= 10 * MS / 1000, "{p50}");
    let ev: Vec<Event> = l.drain_events().collect();
    assert_eq!(
        ev,
        vec![Event {
            at_ns: 5 * MS,
            id: 0,
            duplicate: false,
            kind: EventKind::Delayed {
                delay_ns: 10_000_000
            }
        }]
    );
    assert_eq!(ev[0].to_string(), "5000000 0 delay 10000000");
}

#[test]
fn ticks_use_the_configured_tick_period() {
    let mut l = link("delay 3ticks tick 250us", 1);
    l.enqueue(0, vec![1]);
    assert_eq!(l.next_deadline(), Some(750_000));
}

#[test]
fn random_loss_ratio_within_binomial_bounds() {
    for (seed, pct) in [(1u64, 1.0), (2, 10.0), (3, 50.0)] {
        let mut l = link(&format!("loss {pct}%"), seed);
        let n = 100_000u64;
        for i in 0..n {
            l.enqueue(i * MS, vec![0]);
            while l.poll(i * MS).is_some() {}
        }
        let s = l.stats();
        assert_eq!(s.dropped() + s.sent, n);
        assert_eq!(s.dropped_random, s.dropped());
        assert!(
            within_binomial(s.dropped_random, n, pct / 100.0, 5.0),
            "seed {seed}: loss {pct}% dropped {} of {n}",
            s.dropped_random
        );
    }
}

/// Mean length of runs of consecutive drops.
fn mean_loss_run(l: &mut Link<Vec<u8>>, n: u64) -> (f64, f64) {
    let (mut runs, mut lost, mut in_run) = (0u64, 0u64, false);
    for i in 0..n {
        let q = l.enqueue(i, vec![0]);
        while l.poll(i).is_some() {}
        if q == 0 {
            lost += 1;
            if !in_run {
                runs += 1;
            }
        }
        in_run = q == 0;
    }
    (lost as f64 / runs.max(1) as f64, lost as f64 / n as f64)
}

#[test]
fn loss_correlation_lengthens_bursts_like_netem() {
    let n = 200_000;
    let (run0, rate0) = mean_loss_run(&mut link("loss 50%", 11), n);
    let (run9, rate9) = mean_loss_run(&mut link("loss 50% 90%", 11), n);
    // Independent: mean run 1 / (1 - p) = 2.
    assert!((run0 - 2.0).abs() < 0.05, "seed 11: run {run0}");
    assert!((rate0 - 0.5).abs() < 0.01, "seed 11: rate {rate0}");
    assert!(
        run9 > 2.5 * run0,
        "seed 11: correlated run {run9} vs {run0}"
    );
    // At 50 % the averaging is symmetric: the rate stays near 50 %.
    assert!(
        (rate9 - 0.5).abs() < 0.05,
        "seed 11: correlated rate {rate9}"
    );
    // netem's known quirk: correlation pulls the random value to the middle,
    // so a small loss with correlation drops *less* than asked.
    let (_, rate_small) = mean_loss_run(&mut link("loss 10% 75%", 12), n);
    assert!(
        rate_small < 0.05,
        "seed 12: 'loss 10% 75%' dropped {rate_small}"
    );
}

#[test]
fn gemodel_steady_state_matches_formula() {
    // p = 1%, r = 10%, 1-h = 70%, 1-k = 0.1%.
    let (p, r, bad, good) = (0.01, 0.10, 0.70, 0.001);
    let mut l = link("loss gemodel 1% 10% 70% 0.1%", 21);
    let n = 1_000_000u64;
    for i in 0..n {
        l.enqueue(i, vec![0]);
        while l.poll(i).is_some() {}
    }
    let pi_bad = p / (p + r);
    let expected = (1.0 - pi_bad) * good + pi_bad * bad;
    let got = l.stats().dropped_gemodel as f64 / n as f64;
    assert!(
        (got - expected).abs() < 0.05 * expected,
        "seed 21: GE loss {got} vs formula {expected}"
    );
}

#[test]
fn gemodel_bernoulli_special_case() {
    // 'loss gemodel P' with r = 100%, 1-h = 100%: a Bernoulli-like process with
    // loss p/(p+1) per the steady state (netem's transition-then-loss order).
    let mut l = link("loss gemodel 20%", 22);
    let n = 200_000u64;
    for i in 0..n {
        l.enqueue(i, vec![0]);
        while l.poll(i).is_some() {}
    }
    let expected = 0.2 / 1.2;
    let got = l.stats().dropped_gemodel as f64 / n as f64;
    assert!(
        (got - expected).abs() < 0.01,
        "seed 22: {got} vs {expected}"
    );
}

/// Stationary loss of netem's 4-state chain, by power iteration.
fn four_state_loss(p13: f64, p31: f64, p32: f64, p23: f64, p14: f64) -> f64 {
    // States 1..4 -> index 0..3. Loss when entering 3 or 4.
    let mut pi = [1.0, 0.0, 0.0, 0.0];
    let mut loss = 0.0;
    for _ in 0..100_000 {
        let mut nx = [0.0; 4];
        nx[3] += pi[0] * p14;
        nx[2] += pi[0] * p13;
        nx[0] += pi[0] * (1.0 - p13 - p14);
        nx[2] += pi[1] * p23;
        nx[1] += pi[1] * (1.0 - p23);
        nx[1] += pi[2] * p32;
        nx[0] += pi[2] * p31;
        nx[2] += pi[2] * (1.0 - p31 - p32);
        nx[0] += pi[3];
        loss = nx[2] + nx[3];
        pi = nx;
    }
    loss
}

#[test]
fn four_state_model_steady_state() {
    for (seed, spec, probs) in [
        (31u64, "loss state 1%", (0.01, 0.99, 0.0, 1.0, 0.0)),
        (
            32,
            "loss state 2% 30% 10% 20% 1%",
            (0.02, 0.30, 0.10, 0.20, 0.01),
        ),
    ] {
        let mut l = link(spec, seed);
        let n = 500_000u64;
        for i in 0..n {
            l.enqueue(i, vec![0]);
            while l.poll(i).is_some() {}
        }
        let expected = four_state_loss(probs.0, probs.1, probs.2, probs.3, probs.4);
        let got = l.stats().dropped_state as f64 / n as f64;
        assert!(
            (got - expected).abs() < 0.06 * expected,
            "seed {seed} {spec}: {got} vs {expected}"
        );
    }
}

#[test]
fn uniform_jitter_stays_in_range_and_centres_on_the_delay() {
    let mut l = link("delay 10ms 2ms", 41);
    let out = run(&mut l, &periodic(20_000, 10 * MS));
    let d: Vec<i64> = out
        .iter()
        .map(|d| (d.due_ns - d.arrival_ns) as i64)
        .collect();
    assert!(d
        .iter()
        .all(|&x| (8 * MS as i64..12 * MS as i64).contains(&x)));
    let mean = d.iter().sum::<i64>() as f64 / d.len() as f64;
    assert!((mean - 10e6).abs() < 0.02e6, "seed 41: mean {mean}");
}

fn delay_moments(spec: &str, seed: u64, n: usize) -> (f64, f64, Vec<f64>) {
    let mut l = link(spec, seed);
    // Spacing far above the delay: no interaction between packets.
    let out = run(&mut l, &periodic(n, 100 * MS));
    let d: Vec<f64> = out
        .iter()
        .map(|d| (d.due_ns - d.arrival_ns) as f64)
        .collect();
    let mean = d.iter().sum::<f64>() / n as f64;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    (mean, sd, d)
}

#[test]
fn normal_and_pareto_tables_have_the_right_moments() {
    let (mean, sd, _) = delay_moments("delay 20ms 2ms distribution normal", 42, 50_000);
    assert!((mean - 20e6).abs() < 0.05e6, "seed 42: normal mean {mean}");
    assert!((sd - 2e6).abs() < 0.05e6, "seed 42: normal sd {sd}");
    let (mean, _, d) = delay_moments("delay 20ms 2ms distribution pareto", 43, 50_000);
    assert!((mean - 20e6).abs() < 0.1e6, "seed 43: pareto mean {mean}");
    // Heavy right tail, bounded left: min is mu - 0.667 sigma.
    let min = d.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(min >= 20e6 - 0.67 * 2e6, "seed 43: pareto min {min}");
    let (mean, _, _) = delay_moments("delay 20ms 2ms distribution paretonormal", 44, 50_000);
    assert!(
        (mean - 20e6).abs() < 0.1e6,
        "seed 44: paretonormal mean {mean}"
    );
}

/// netem reduces the correlated random value modulo 2 * jitter (uniform) or
/// modulo the table size before using it, which keeps only its low bits: the
/// delays come out almost uncorrelated whatever the correlation. This model
/// does the same arithmetic, so it shows the same (documented) weakness.
#[test]
fn delay_correlation_is_as_weak_as_netems() {
    let lag1 = |spec: &str| {
        let (mean, sd, d) = delay_moments(spec, 45, 20_000);
        d.windows(2)
            .map(|w| (w[0] - mean) * (w[1] - mean))
            .sum::<f64>()
            / (d.len() as f64 * sd * sd)
    };
    assert!(lag1("delay 20ms 5ms").abs() < 0.05);
    assert!(lag1("delay 20ms 5ms 90%").abs() < 0.05);
    assert!(lag1("delay 20ms 5ms 90% distribution normal").abs() < 0.05);
}

#[test]
fn jitter_larger_than_spacing_reorders_like_netem() {
    // 1 kHz with 5 ms of jitter: netem's tfifo sends in due-time order.
    let mut l = link("delay 20ms 5ms", 51);
    let out = run(&mut l, &periodic(2000, MS));
    let inversions = out.windows(2).filter(|w| w[1].id < w[0].id).count();
    assert!(inversions > 100, "seed 51: only {inversions} inversions");
    // Due times are non-decreasing: the order *is* the due order.
    assert!(out.windows(2).all(|w| w[0].due_ns <= w[1].due_ns));
}

#[test]
fn order_preserving_bunches_instead_of_reordering() {
    let mut l = link("delay 20ms 5ms order-preserving", 51);
    let out = run(&mut l, &periodic(2000, MS));
    assert!(out.windows(2).all(|w| w[0].id < w[1].id));
    // Every packet is still delayed at least by its own sample's lower bound.
    assert!(out.iter().all(|d| d.due_ns - d.arrival_ns >= 15 * MS));
}

#[test]
fn reorder_gap_pattern() {
    // Every 5th packet (ids 4, 9, 14, ...) is sent at once.
    let mut l = link("delay 10ms reorder 100% gap 5", 61);
    let out = run(&mut l, &periodic(50, MS));
    let reordered: Vec<u64> = out.iter().filter(|d| d.reordered).map(|d| d.id).collect();
    assert_eq!(reordered, (0..10).map(|k| 5 * k + 4).collect::<Vec<_>>());
    for d in &out {
        let delay = d.due_ns - d.arrival_ns;
        assert_eq!(delay, if d.reordered { 0 } else { 10 * MS }, "id {}", d.id);
    }
    assert_eq!(l.stats().reordered, 10);
    // Packet 4 overtakes 0..3, still queued.
    let order: Vec<u64> = out.iter().take(6).map(|d| d.id).collect();
    assert_eq!(order, vec![4, 9, 0, 1, 2, 3]);
}

#[test]
fn reorder_probability_with_gap_one() {
    let mut l = link("delay 10ms reorder 25%", 62);
    let n = 40_000u64;
    let out = run(&mut l, &periodic(n as usize, MS));
    let r = out.iter().filter(|d| d.reordered).count() as u64;
    assert!(within_binomial(r, n, 0.25, 5.0), "seed 62: {r} of {n}");
}

#[test]
fn reordered_packets_leave_newest_first_like_netems_queue_head() {
    let mut l = link("delay 10ms reorder 100%", 63);
    l.enqueue(0, vec![0]);
    l.enqueue(0, vec![1]);
    assert_eq!(l.poll(0).unwrap().id, 1);
    assert_eq!(l.poll(0).unwrap().id, 0);
}

#[test]
fn rate_spaces_packets_by_their_serialisation_time() {
    // 125 B at 1 mbit/s = 1 ms each; a burst of 5 at t = 0.
    let mut l = link("rate 1mbit", 71);
    for _ in 0..5 {
        l.enqueue(0, vec![0; 125]);
    }
    let mut due = Vec::new();
    while let Some(t) = l.next_deadline() {
        due.push(l.poll(t).unwrap().due_ns);
    }
    assert_eq!(due, vec![MS, 2 * MS, 3 * MS, 4 * MS, 5 * MS]);
    // With a delay, the delay overlaps the queueing (netem's "time bonus").
    let mut l = link("delay 10ms rate 1mbit 25", 72);
    for _ in 0..3 {
        l.enqueue(0, vec![0; 100]);
    }
    let due: Vec<u64> =
        std::iter::from_fn(|| l.next_deadline().map(|t| l.poll(t).unwrap().due_ns)).collect();
    assert_eq!(due, vec![11 * MS, 12 * MS, 13 * MS]);
}

#[test]
fn rate_never_reorders_even_with_jitter() {
    let mut l = link("delay 20ms 10ms rate 100mbit", 73);
    let out = run(&mut l, &periodic(5000, MS));
    assert!(out.windows(2).all(|w| w[0].id < w[1].id), "seed 73");
}

#[test]
fn queue_limit_drops_arrivals_beyond_it() {
    let mut l = link("delay 1s limit 5", 81);
    let queued: Vec<usize> = (0..10).map(|_| l.enqueue(0, vec![0])).collect();
    assert_eq!(queued, vec![1, 1, 1, 1, 1, 0, 0, 0, 0, 0]);
    assert_eq!(l.queue_len(), 5);
    assert_eq!(l.stats().dropped_queue_limit, 5);
    let drops = l
        .drain_events()
        .filter(|e| e.kind == EventKind::Dropped(DropReason::QueueLimit))
        .count();
    assert_eq!(drops, 5);
    // Room again once packets leave.
    assert!(l.poll(1_000_000_000).is_some());
    assert_eq!(l.enqueue(1_000_000_000, vec![0]), 1);
}

#[test]
fn default_limit_is_1000_packets() {
    let mut l = link("delay 1s", 82);
    let queued: usize = (0..1500).map(|_| l.enqueue(0, vec![0])).sum();
    assert_eq!(queued, 1000);
}

#[test]
fn duplicate_sends_the_copy_first_and_uncorrupted() {
    let mut l = link("delay 1ms duplicate 100%", 91);
    l.enqueue(0, vec![7; 4]);
    let a = l.poll(MS).unwrap();
    let b = l.poll(MS).unwrap();
    assert!(a.duplicate && !b.duplicate);
    assert_eq!((a.id, b.id), (0, 0));
    assert_eq!(l.stats().duplicated, 1);
    assert_eq!(l.stats().sent, 2);
    // The original is corrupted after the copy was taken.
    let mut l = link("duplicate 100% corrupt 100%", 92);
    l.enqueue(0, vec![0; 16]);
    let copy = l.poll(0).unwrap();
    let orig = l.poll(0).unwrap();
    // Each went through corruption on its own: exactly one bit each.
    for d in [&copy, &orig] {
        let ones: u32 = d.packet.iter().map(|b| b.count_ones()).sum();
        assert_eq!(ones, 1);
        let (byte, bit) = d.corrupted.unwrap();
        assert_eq!(d.packet[byte as usize], 1 << bit);
    }
}

#[test]
fn duplicated_and_lost_cancel_out() {
    // netem: count = 1 + dup - loss; with both, one copy goes on.
    let mut l = link("loss 100% duplicate 100%", 93);
    assert_eq!(l.enqueue(0, vec![0]), 1);
    let d = l.poll(0).unwrap();
    assert!(!d.duplicate);
    assert_eq!(l.stats().dropped(), 0);
    assert_eq!(l.stats().duplicated, 0);
}

#[test]
fn corrupt_flips_exactly_one_logged_bit() {
    let mut l = link("corrupt 100%", 94);
    for i in 0..200u64 {
        let payload = vec![0u8; 1 + (i as usize % 40)];
        l.enqueue(i, payload);
        let d = l.poll(i).unwrap();
        let ones: u32 = d.packet.iter().map(|b| b.count_ones()).sum();
        assert_eq!(ones, 1, "packet {i}");
    }
    let ev: Vec<Event> = l.drain_events().collect();
    assert_eq!(ev.len(), 200);
    assert!(ev
        .iter()
        .all(|e| matches!(e.kind, EventKind::Corrupted { bit, .. } if bit < 8)));
    // Empty payloads are left alone.
    let mut l = link("corrupt 100%", 95);
    l.enqueue(0, Vec::new());
    assert_eq!(l.poll(0).unwrap().corrupted, None);
}

#[test]
fn streams_are_independent_loss_pattern_ignores_delay() {
    let pattern = |spec: &str| {
        let mut l = link(spec, 101);
        (0..2000u64)
            .map(|i| l.enqueue(i * MS, vec![0]))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        pattern("loss 10%"),
        pattern("loss 10% delay 5ms 2ms corrupt 3%")
    );
}

/// Full run's deliveries and event log.
fn trace(spec: &str, seed: u64) -> (Vec<Delivered<Vec<u8>>>, Vec<Event>) {
    let mut l = link(spec, seed);
    let arrivals: Vec<u64> = (0..3000u64)
        .map(|i| i * MS + (i * 7919) % 300_000)
        .collect();
    let mut out = Vec::new();
    let mut events = Vec::new();
    for (i, &t) in arrivals.iter().enumerate() {
        drain_until(&mut l, t, &mut out);
        l.enqueue(t, (i as u64).to_le_bytes().to_vec());
        events.extend(l.drain_events());
    }
    while let Some(d) = l.next_deadline() {
        out.push(l.poll(d).unwrap());
    }
    (out, events)
}

#[test]
fn same_seed_same_log() {
    let spec = "delay 10ms 4ms 30% distribution paretonormal loss gemodel 2% 20% 80% 0.5% \
                duplicate 3% corrupt 2% 10% reorder 10% gap 3 limit 10";
    let a = trace(spec, 2024);
    let b = trace(spec, 2024);
    assert_eq!(a, b, "seed 2024 not reproducible");
    let c = trace(spec, 2025);
    assert_ne!(a.1, c.1, "seeds 2024 and 2025 gave the same log");
    // The log saw every kind of impairment.
    let kinds = |k: fn(&EventKind) -> bool| a.1.iter().any(|e| k(&e.kind));
    assert!(kinds(|k| matches!(
        k,
        EventKind::Dropped(DropReason::GeModel)
    )));
    assert!(kinds(|k| matches!(
        k,
        EventKind::Dropped(DropReason::QueueLimit)
    )));
    assert!(kinds(|k| matches!(k, EventKind::Duplicated)));
    assert!(kinds(|k| matches!(k, EventKind::Corrupted { .. })));
    assert!(kinds(|k| matches!(k, EventKind::Reordered)));
    assert!(kinds(|k| matches!(k, EventKind::Delayed { .. })));
}

#[test]
fn log_is_bounded_and_counts_what_it_lost() {
    let mut l = link("delay 1ms", 111);
    l.set_log_capacity(10);
    for i in 0..25 {
        l.enqueue(i, vec![0]);
    }
    assert_eq!(l.drain_events().count(), 10);
    assert_eq!(l.events_lost(), 15);
    l.set_log_capacity(0);
    l.enqueue(30, vec![0]);
    assert_eq!(l.drain_events().count(), 0);
    assert_eq!(l.events_lost(), 15, "logging off loses nothing");
}

#[test]
fn time_going_backwards_is_clamped() {
    let mut l = link("delay 10ms", 121);
    l.enqueue(100 * MS, vec![0]);
    l.enqueue(50 * MS, vec![1]); // counts as arriving at 100 ms
    let a = l.poll(110 * MS).unwrap();
    let b = l.poll(110 * MS).unwrap();
    assert_eq!((a.id, b.id), (0, 1));
    assert_eq!(b.arrival_ns, 100 * MS);
}

#[test]
fn stats_count_everything() {
    let (out, _) = trace("loss 5% duplicate 5% corrupt 5%", 131);
    let mut l = link("loss 5% duplicate 5% corrupt 5%", 131);
    for i in 0..3000u64 {
        l.enqueue(i, vec![0; 8]);
        while l.poll(i).is_some() {}
    }
    let s = l.stats();
    assert_eq!(s.received, 3000);
    assert_eq!(s.sent, 3000 - s.dropped() + s.duplicated);
    assert!(s.dropped_random > 0 && s.duplicated > 0 && s.corrupted > 0);
    assert!(!out.is_empty());
    let line = s.to_string();
    assert!(line.starts_with("received=3000 sent="), "{line}");
}

#[test]
fn distribution_names_match_tables() {
    assert!(crate::dist::table(Distribution::Uniform).is_none());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// With `order-preserving`, nothing overtakes: ids leave in arrival order
    /// (a duplicate right before its original), whatever the jitter, loss,
    /// duplication, rate or polling times.
    #[test]
    fn order_preserving_never_reorders(
        seed in any::<u64>(),
        delay_ms in 0u64..30,
        jitter_ms in 0u64..30,
        corr in 0u32..100,
        dist in 0usize..4,
        loss in 0u32..30,
        dup in 0u32..30,
        rate in proptest::option::of(100u64..100_000),
        gaps in proptest::collection::vec(0u64..3_000_000, 1..400),
        poll_every in 1usize..5,
    ) {
        let dist = ["uniform", "normal", "pareto", "paretonormal"][dist];
        let dist = if delay_ms > 0 && jitter_ms > 0 { format!(" distribution {dist}") } else { String::new() };
        let rate = rate.map(|r| format!(" rate {r}kbit")).unwrap_or_default();
        let spec = format!(
            "delay {delay_ms}ms {jitter_ms}ms {corr}%{dist} loss {loss}% duplicate {dup}%{rate} order-preserving"
        );
        let mut l = link(&spec, seed);
        let mut t = 0;
        let mut out = Vec::new();
        for (i, g) in gaps.iter().enumerate() {
            t += g;
            l.enqueue(t, (i as u64).to_le_bytes().to_vec());
            if i % poll_every == 0 {
                while let Some(d) = l.poll(t) { out.push(d); }
            }
        }
        while let Some(d) = l.next_deadline() { out.push(l.poll(d).unwrap()); }
        for w in out.windows(2) {
            let ok = w[0].id < w[1].id || (w[0].id == w[1].id && w[0].duplicate && !w[1].duplicate);
            prop_assert!(ok, "seed {} spec '{}': {} then {}", seed, spec, w[0].id, w[1].id);
        }
    }

    /// Whatever the config, the model never panics, conserves packets and never
    /// hands a packet out before it is due.
    #[test]
    fn conservation_and_never_early(
        seed in any::<u64>(),
        spec in prop_oneof![
            Just("delay 5ms 10ms"),
            Just("delay 10ms 3ms 50% distribution pareto reorder 30% 20% gap 2"),
            Just("loss state 5% 20% 10% 30% 2% duplicate 10% limit 7"),
            Just("delay 1ms rate 500kbit -10 53 5 corrupt 50%"),
            Just("delay 2ms 1ms distribution normal loss gemodel 10% 30% 90% 1%"),
        ],
        gaps in proptest::collection::vec(0u64..2_000_000, 1..300),
    ) {
        let mut l = link(spec, seed);
        let mut t = 0;
        let mut sent = 0u64;
        for (i, g) in gaps.iter().enumerate() {
            t += g;
            l.enqueue(t, vec![i as u8; 1 + i % 50]);
            while let Some(d) = l.poll(t) {
                prop_assert!(d.due_ns <= t || d.reordered);
                sent += 1;
            }
        }
        while let Some(d) = l.next_deadline() {
            l.poll(d).unwrap();
            sent += 1;
        }
        let s = l.stats();
        prop_assert_eq!(s.sent, sent);
        prop_assert_eq!(s.received + s.duplicated, s.sent + s.dropped());
    }
}
