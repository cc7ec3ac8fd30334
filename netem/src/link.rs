//! The sans-IO link: packets in with their arrival time, packets out when due.
//!
//! [`Link::enqueue`] follows the kernel's `netem_enqueue()` step by step
//! (duplicate?, lost?, corrupt?, queue full?, the duplicate's own pass,
//! reorder or delay), and [`Link::poll`] its `netem_dequeue()`: reordered
//! packets first (newest first, as netem puts them at the queue's head), then
//! the time-sorted queue (`tfifo`) in order of due time, ties in arrival order.
//! There is no clock: every call takes `now` in ns since an epoch of the
//! caller's choice, so a seed and the same arrival times give the same output.

use crate::config::{Loss, NetemConfig, MAX_JITTER_NS};
use crate::dist;
use crate::rng::{Correlated, StreamId};
use crate::stats::{DropReason, LinkStats};
use std::cmp::Ordering;
use std::collections::{BinaryHeap, VecDeque};
use std::fmt;

/// A time, ns since an epoch chosen by the caller (e.g. `Duration::as_nanos()`
/// of `Instant::now() - start`).
pub type TimeNs = u64;

/// Default bound on buffered log events (see [`Link::set_log_capacity`]).
pub const DEFAULT_LOG_CAPACITY: usize = 8192;

/// What the link needs from a payload: cloning (for `duplicate`) and bit access
/// (for `corrupt`). A payload of length 0 is never corrupted.
pub trait Packet: Clone {
    /// Length used for corruption and for `rate`, bytes.
    fn len_bytes(&self) -> usize;
    /// Inverts bit `bit` (0 = least significant) of byte `byte` (< `len_bytes()`).
    fn flip_bit(&mut self, byte: usize, bit: u8);
}

impl Packet for Vec<u8> {
    fn len_bytes(&self) -> usize {
        self.len()
    }
    fn flip_bit(&mut self, byte: usize, bit: u8) {
        self[byte] ^= 1 << bit;
    }
}

impl Packet for Box<[u8]> {
    fn len_bytes(&self) -> usize {
        self.len()
    }
    fn flip_bit(&mut self, byte: usize, bit: u8) {
        self[byte] ^= 1 << bit;
    }
}

impl<const N: usize> Packet for [u8; N] {
    fn len_bytes(&self) -> usize {
        N
    }
    fn flip_bit(&mut self, byte: usize, bit: u8) {
        self[byte] ^= 1 << bit;
    }
}

/// What happened to a packet (one [`Event`] each).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EventKind {
    /// Dropped, and why.
    Dropped(DropReason),
    /// A copy of this packet was queued (the copy's events carry `duplicate`).
    Duplicated,
    /// Bit `bit` (0 = LSB) of byte `byte` was inverted.
    Corrupted {
        /// Byte index in the payload.
        byte: u32,
        /// Bit index in that byte, 0 = least significant.
        bit: u8,
    },
    /// Sent at once, ahead of the queue (netem's `reorder`).
    Reordered,
    /// Scheduled `delay_ns` after arrival (may be negative when jitter exceeds
    /// the delay: such a packet is due at once, and sorts before packets due now).
    Delayed {
        /// Due time minus arrival time, ns.
        delay_ns: i64,
    },
}

/// One entry of the event log.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Event {
    /// When it happened (the `now` of the `enqueue` call), ns.
    pub at_ns: TimeNs,
    /// Arrival index of the packet (0 for the first packet enqueued).
    pub id: u64,
    /// True for the copy made by `duplicate`.
    pub duplicate: bool,
    /// What happened.
    pub kind: EventKind,
}

impl fmt::Display for Event {
    /// `AT_NS ID[d] WHAT`, e.g. `1000000 17 drop random`, `1000000 17d delay 10250000`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} {}{} ",
            self.at_ns,
            self.id,
            if self.duplicate { "d" } else { "" }
        )?;
        match self.kind {
            EventKind::Dropped(r) => write!(f, "drop {r}"),
            EventKind::Duplicated => f.write_str("duplicate"),
            EventKind::Corrupted { byte, bit } => write!(f, "corrupt byte={byte} bit={bit}"),
            EventKind::Reordered => f.write_str("reorder"),
            EventKind::Delayed { delay_ns } => write!(f, "delay {delay_ns}"),
        }
    }
}

/// A packet leaving the link.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Delivered<P> {
    /// The payload (possibly corrupted).
    pub packet: P,
    /// Arrival index of the original packet.
    pub id: u64,
    /// True for the copy made by `duplicate`.
    pub duplicate: bool,
    /// When it was enqueued, ns.
    pub arrival_ns: TimeNs,
    /// When it became due, ns (>= `arrival_ns`); it leaves at the `poll` time.
    pub due_ns: TimeNs,
    /// The bit flipped by `corrupt`, if any: (byte, bit).
    pub corrupted: Option<(u32, u8)>,
    /// True if `reorder` sent it ahead of the queue.
    pub reordered: bool,
}

struct Entry<P> {
    /// netem's `time_to_send`.
    tts: TimeNs,
    /// Insertion order: ties in `tts` leave in arrival order, as in netem.
    seq: u64,
    id: u64,
    duplicate: bool,
    arrival_ns: TimeNs,
    corrupted: Option<(u32, u8)>,
    reordered: bool,
    packet: P,
}

impl<P> PartialEq for Entry<P> {
    fn eq(&self, o: &Self) -> bool {
        (self.tts, self.seq) == (o.tts, o.seq)
    }
}
impl<P> Eq for Entry<P> {}
impl<P> PartialOrd for Entry<P> {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl<P> Ord for Entry<P> {
    /// Reversed: `BinaryHeap` is a max-heap, the earliest due must come first.
    fn cmp(&self, o: &Self) -> Ordering {
        (o.tts, o.seq).cmp(&(self.tts, self.seq))
    }
}

/// The loss generator with its scaled parameters (`struct clgstate`).
#[derive(Clone, Copy, Debug)]
enum LossModel {
    None,
    Random(u32),
    /// a1 = p13, a2 = p31, a3 = p32, a4 = p14, a5 = p23.
    State {
        a1: u32,
        a2: u32,
        a3: u32,
        a4: u32,
        a5: u32,
    },
    /// a1 = p, a2 = r, a3 = h (the kernel's, i.e. 1 - "1-h"), a4 = 1-k.
    Ge {
        a1: u32,
        a2: u32,
        a3: u32,
        a4: u32,
    },
}

/// A config resolved to the kernel's integer parameters.
#[derive(Clone, Debug)]
struct Params {
    latency_ns: i64,
    jitter_ns: i64,
    table: Option<&'static [i16]>,
    loss: LossModel,
    duplicate: u32,
    corrupt: u32,
    reorder: u32,
    /// 0 = no reordering.
    gap: u64,
    rate: Option<crate::config::Rate>,
    limit: usize,
    order_preserving: bool,
}

impl Params {
    fn new(c: &NetemConfig) -> Params {
        let tick = c.tick_ns.max(1);
        let (latency, jitter, table) = match &c.delay {
            Some(d) => (
                d.latency.to_ns(tick).min(i64::MAX as u64) as i64,
                d.jitter.to_ns(tick).min(MAX_JITTER_NS) as i64,
                dist::table(d.distribution),
            ),
            None => (0, 0, None),
        };
        let loss = match c.loss {
            None => LossModel::None,
            Some(Loss::Random(ch)) => LossModel::Random(ch.probability.0),
            Some(Loss::State {
                p13,
                p31,
                p32,
                p23,
                p14,
            }) => LossModel::State {
                a1: p13.0,
                a2: p31.0,
                a3: p32.0,
                a4: p14.0,
                a5: p23.0,
            },
            Some(Loss::GeModel {
                p,
                r,
                one_minus_h,
                one_minus_k,
            }) => LossModel::Ge {
                a1: p.0,
                a2: r.0,
                a3: u32::MAX - one_minus_h.0,
                a4: one_minus_k.0,
            },
        };
        let (reorder, gap) = match c.reorder {
            Some(r) if !r.chance.probability.is_zero() => {
                (r.chance.probability.0, u64::from(r.gap.max(1)))
            }
            _ => (0, 0),
        };
        Params {
            latency_ns: latency,
            jitter_ns: jitter,
            table,
            loss,
            duplicate: c.duplicate.map_or(0, |d| d.probability.0),
            corrupt: c.corrupt.map_or(0, |d| d.probability.0),
            reorder,
            gap,
            rate: c.rate.filter(|r| r.bytes_per_s > 0),
            limit: c.limit_packets as usize,
            order_preserving: c.order_preserving,
        }
    }
}

/// One direction of an impaired link with netem's semantics. See the module docs.
pub struct Link<P> {
    config: NetemConfig,
    seed: u64,
    p: Params,
    delay_rng: Correlated,
    loss_rng: Correlated,
    dup_rng: Correlated,
    corrupt_rng: Correlated,
    reorder_rng: Correlated,
    /// Markov state of `loss state` / `loss gemodel` (1-based, as the kernel).
    clg_state: u8,
    /// netem's reorder `counter`: packets delayed since the last reordered one.
    counter: u64,
    /// The time-sorted queue (netem's tfifo).
    tfifo: BinaryHeap<Entry<P>>,
    /// Largest `tts` in `tfifo` (it leaves last, so this stays exact).
    tfifo_max_tts: TimeNs,
    /// Reordered packets (netem's `sch->q`): pushed at the front, sent first.
    head: VecDeque<Entry<P>>,
    seq: u64,
    next_id: u64,
    now: TimeNs,
    events: Vec<Event>,
    log_capacity: usize,
    events_lost: u64,
    stats: LinkStats,
}

impl<P: Packet> Link<P> {
    /// A link with `cfg`'s impairments and random streams from `seed`.
    ///
    /// Never fails: out-of-range values (see [`NetemConfig::validate`]) are
    /// clamped as the kernel clamps them (jitter to `INT_MAX` ns, gap 0 to 1,
    /// a zero rate to no rate).
    pub fn new(cfg: NetemConfig, seed: u64) -> Link<P> {
        let p = Params::new(&cfg);
        let corr = |c: Option<crate::config::Chance>| c.map_or(0, |c| c.correlation.0);
        let delay_corr = cfg.delay.map_or(0, |d| d.correlation.0);
        let loss_corr = match cfg.loss {
            Some(Loss::Random(c)) => c.correlation.0,
            _ => 0,
        };
        let reorder_corr = cfg.reorder.map_or(0, |r| r.chance.correlation.0);
        Link {
            delay_rng: Correlated::new(seed, StreamId::Delay, delay_corr),
            loss_rng: Correlated::new(seed, StreamId::Loss, loss_corr),
            dup_rng: Correlated::new(seed, StreamId::Duplicate, corr(cfg.duplicate)),
            corrupt_rng: Correlated::new(seed, StreamId::Corrupt, corr(cfg.corrupt)),
            reorder_rng: Correlated::new(seed, StreamId::Reorder, reorder_corr),
            clg_state: 1,
            counter: 0,
            tfifo: BinaryHeap::with_capacity(p.limit.min(1024)),
            tfifo_max_tts: 0,
            head: VecDeque::new(),
            seq: 0,
            next_id: 0,
            now: 0,
            events: Vec::new(),
            log_capacity: DEFAULT_LOG_CAPACITY,
            events_lost: 0,
            stats: LinkStats::default(),
            config: cfg,
            seed,
            p,
        }
    }

    /// The configuration this link was built with.
    pub fn config(&self) -> &NetemConfig {
        &self.config
    }

    /// The seed this link was built with.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Counters and delay histogram so far.
    pub fn stats(&self) -> &LinkStats {
        &self.stats
    }

    /// Packets queued (netem's `qlen`, compared with `limit`).
    pub fn queue_len(&self) -> usize {
        self.tfifo.len() + self.head.len()
    }

    /// Bounds the buffered event log to `capacity` events (0 turns logging off).
    /// Events beyond a non-zero bound are counted in [`Link::events_lost`], not
    /// stored; drain with [`Link::drain_events`] to make room.
    pub fn set_log_capacity(&mut self, capacity: usize) {
        self.log_capacity = capacity;
        self.events.truncate(capacity);
    }

    /// Takes the buffered events, oldest first.
    pub fn drain_events(&mut self) -> std::vec::Drain<'_, Event> {
        self.events.drain(..)
    }

    /// Events not logged because the buffer was full.
    pub fn events_lost(&self) -> u64 {
        self.events_lost
    }

    /// When the next packet is due, ns: `Some(t)` with `t <= now` means "now".
    pub fn next_deadline(&self) -> Option<TimeNs> {
        match self.head.front() {
            Some(e) => Some(e.tts),
            None => self.tfifo.peek().map(|e| e.tts),
        }
    }

    /// Takes `packet` arriving at `now_ns` (times must not go backwards; an
    /// earlier time counts as the latest seen). Returns how many copies were
    /// queued: 0 (dropped), 1, or 2 (duplicated).
    pub fn enqueue(&mut self, now_ns: TimeNs, packet: P) -> usize {
        let now = self.advance(now_ns);
        let id = self.next_id;
        self.next_id += 1;
        self.stats.received += 1;
        self.enqueue_one(now, id, false, packet)
    }

    /// Hands out the next packet due at `now_ns`, if any. Call until `None`.
    pub fn poll(&mut self, now_ns: TimeNs) -> Option<Delivered<P>> {
        let now = self.advance(now_ns);
        let e = match self.head.pop_front() {
            Some(e) => e,
            None => {
                if self.tfifo.peek()?.tts > now {
                    return None;
                }
                let e = self.tfifo.pop()?;
                if self.tfifo.is_empty() {
                    self.tfifo_max_tts = 0;
                }
                e
            }
        };
        let due_ns = e.tts.max(e.arrival_ns);
        self.stats.sent += 1;
        self.stats.delay_ns.saturating_record(due_ns - e.arrival_ns);
        Some(Delivered {
            packet: e.packet,
            id: e.id,
            duplicate: e.duplicate,
            arrival_ns: e.arrival_ns,
            due_ns,
            corrupted: e.corrupted,
            reordered: e.reordered,
        })
    }

    fn advance(&mut self, now: TimeNs) -> TimeNs {
        self.now = self.now.max(now);
        self.now
    }

    fn log(&mut self, at_ns: TimeNs, id: u64, duplicate: bool, kind: EventKind) {
        if self.events.len() < self.log_capacity {
            self.events.push(Event {
                at_ns,
                id,
                duplicate,
                kind,
            });
        } else if self.log_capacity > 0 {
            self.events_lost += 1;
        }
    }

    /// The tail time netem's rate code measures from: the latest of the
    /// reorder queue's tail and the tfifo's last packet.
    fn last_tts(&self) -> Option<TimeNs> {
        let head = self.head.back().map(|e| e.tts);
        let tfifo = (!self.tfifo.is_empty()).then_some(self.tfifo_max_tts);
        head.max(tfifo)
    }

    /// `loss_event()`: `Some(reason)` if this packet is lost.
    fn loss_event(&mut self) -> Option<DropReason> {
        match self.p.loss {
            LossModel::None => None,
            LossModel::Random(p) => {
                (p != 0 && p >= self.loss_rng.next()).then_some(DropReason::Random)
            }
            LossModel::State { a1, a2, a3, a4, a5 } => {
                let rnd = self.loss_rng.raw();
                let (a1, a2, a3, a4) = (u64::from(a1), u64::from(a2), u64::from(a3), u64::from(a4));
                let r = u64::from(rnd);
                let lost = match self.clg_state {
                    1 => {
                        if r < a4 {
                            self.clg_state = 4;
                            true
                        } else if r < a1 + a4 {
                            self.clg_state = 3;
                            true
                        } else {
                            false
                        }
                    }
                    2 => {
                        if rnd < a5 {
                            self.clg_state = 3;
                            true
                        } else {
                            false
                        }
                    }
                    3 => {
                        if r < a3 {
                            self.clg_state = 2;
                            false
                        } else if r < a2 + a3 {
                            self.clg_state = 1;
                            false
                        } else {
                            true
                        }
                    }
                    _ => {
                        self.clg_state = 1;
                        false
                    }
                };
                lost.then_some(DropReason::State)
            }
            LossModel::Ge { a1, a2, a3, a4 } => {
                let lost = if self.clg_state == 1 {
                    if self.loss_rng.raw() < a1 {
                        self.clg_state = 2;
                    }
                    self.loss_rng.raw() < a4
                } else {
                    if self.loss_rng.raw() < a2 {
                        self.clg_state = 1;
                    }
                    self.loss_rng.raw() > a3
                };
                lost.then_some(DropReason::GeModel)
            }
        }
    }

    fn enqueue_one(&mut self, now: TimeNs, id: u64, is_dup: bool, mut packet: P) -> usize {
        // Random duplication (a duplicate is never duplicated again).
        let mut count = 1;
        if !is_dup && self.p.duplicate != 0 && self.p.duplicate >= self.dup_rng.next() {
            count += 1;
        }
        // Drop packet? Duplicated and lost cancel out: one copy goes on.
        if let Some(reason) = self.loss_event() {
            count -= 1;
            if count == 0 {
                self.stats.count_drop(reason);
                self.log(now, id, is_dup, EventKind::Dropped(reason));
                return 0;
            }
        }
        // The copy is taken before corruption, as netem clones before mangling.
        let copy = (count > 1).then(|| packet.clone());
        let mut corrupted = None;
        if self.p.corrupt != 0 && self.p.corrupt >= self.corrupt_rng.next() {
            let len = packet.len_bytes();
            if len > 0 {
                let byte = self.corrupt_rng.below(len as u64) as usize;
                let bit = self.corrupt_rng.below(8) as u8;
                packet.flip_bit(byte, bit);
                let byte = byte.min(u32::MAX as usize) as u32;
                corrupted = Some((byte, bit));
                self.stats.corrupted += 1;
                self.log(now, id, is_dup, EventKind::Corrupted { byte, bit });
            }
        }
        if self.queue_len() >= self.p.limit {
            self.stats.dropped_queue_limit += 1;
            self.log(now, id, is_dup, EventKind::Dropped(DropReason::QueueLimit));
            return 0;
        }
        let mut queued = 0;
        if let Some(c) = copy {
            // netem re-enqueues the copy at the root before placing the original.
            self.stats.duplicated += 1;
            self.log(now, id, false, EventKind::Duplicated);
            queued += self.enqueue_one(now, id, true, c);
        }
        let seq = self.seq;
        self.seq += 1;
        let reorder_now = self.p.gap != 0
            && self.counter >= self.p.gap - 1
            && self.p.reorder >= self.reorder_rng.next();
        if reorder_now {
            self.counter = 0;
            self.stats.reordered += 1;
            self.log(now, id, is_dup, EventKind::Reordered);
            self.head.push_front(Entry {
                tts: now,
                seq,
                id,
                duplicate: is_dup,
                arrival_ns: now,
                corrupted,
                reordered: true,
                packet,
            });
        } else {
            let tts = self.schedule(now, &packet);
            self.counter += 1;
            let delay_ns = (i128::from(tts) - i128::from(now)) as i64;
            if delay_ns != 0 {
                self.log(now, id, is_dup, EventKind::Delayed { delay_ns });
            }
            self.tfifo_max_tts = if self.tfifo.is_empty() {
                tts
            } else {
                self.tfifo_max_tts.max(tts)
            };
            self.tfifo.push(Entry {
                tts,
                seq,
                id,
                duplicate: is_dup,
                arrival_ns: now,
                corrupted,
                reordered: false,
                packet,
            });
        }
        queued + 1
    }

    /// The due time of a packet arriving at `now` on the delay path.
    fn schedule(&mut self, now: TimeNs, packet: &P) -> TimeNs {
        let delay = if self.p.jitter_ns == 0 {
            self.p.latency_ns
        } else {
            let rnd = self.delay_rng.next();
            dist::tabledist(self.p.latency_ns, self.p.jitter_ns, rnd, self.p.table)
        };
        let mut base = i128::from(now);
        let mut delay = i128::from(delay);
        if let Some(rate) = self.p.rate {
            // netem: the last queued packet is the reference point; the time it
            // is ahead of now counts against this packet's delay.
            if let Some(last) = self.last_tts() {
                let last = i128::from(last);
                delay = (delay - (last - base)).max(0);
                base = last;
            }
            delay += i128::from(rate.packet_time_ns(packet.len_bytes()));
        }
        let mut tts = base + delay;
        if self.p.order_preserving {
            if let Some(last) = self.last_tts() {
                tts = tts.max(i128::from(last));
            }
        }
        tts.clamp(0, i128::from(u64::MAX)) as TimeNs
    }
}

impl<P> fmt::Debug for Link<P> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Link")
            .field("config", &self.config.to_string())
            .field("seed", &self.seed)
            .field("queued", &(self.tfifo.len() + self.head.len()))
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests;
