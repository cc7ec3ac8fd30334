//! The offline execution of the loop with the nominal schedule: every user sees the
//! other's velocity exactly `d` ticks late and applies the VE force of the same tick.
//! This is the "one model" that the networked lockstep run must reproduce bit for bit.
//!
//! With uplink/downlink delays (`LoopConfig::uplink`, `downlink`) the server's VE step
//! at tick m uses `Y_i[m − u_i]` and user i applies the server force of tick `n − w_i`;
//! the cross path is then `LoopConfig::cross_delays` long. Zero-length delay lines
//! return their input, so u = w = 0 is the plain loop bit for bit.

use super::config::{ConfigError, LoopConfig};
use super::delay::DelayLine;
use super::record::{ServerRow, UserRow, FLAG_WAVE_ZERO};
use super::scheme::tdpa::{tdpa_step, TdpaPort, TdpaTick};
use super::scheme::wave::{wave_send, WaveChannel, WaveReceive};
use super::scheme::wave_drift::{WaveEnd, WaveIntegrals, WaveSample};
use super::scheme::Scheme;
use super::server_step::{ve_step, VeState};
use super::user::UserSide;
use crate::plant::AnyDevice;

/// The complete state of the two-user loop between ticks.
#[derive(Debug, Clone)]
pub struct LoopState {
    cfg: LoopConfig,
    users: [UserSide; 2],
    ve: VeState,
    /// `delays[0]` delays X₂ for user 1 (d21); `delays[1]` delays X₁ for user 2 (d12);
    /// their lengths are [`LoopConfig::cross_delays`].
    delays: [DelayLine; 2],
    /// Uplink lines: `Y_i` on its way to the server (u_i ticks).
    uplink: [DelayLine; 2],
    /// Downlink lines: the server's `C_i` on its way to user i (w_i ticks).
    downlink: [DelayLine; 2],
    /// [`LoopConfig::cross_delays`].
    cross: [usize; 2],
    /// With tick-domain jitter: each user's recent velocities by tick modulo the
    /// length, which [`TickJitter::source_tick`](super::jitter::TickJitter::source_tick)
    /// picks from (the server relays from its own history with the same function).
    history: [Vec<[f64; 3]>; 2],
    /// The wave scheme's channels ([`Scheme::Wave`]): `waves[0]` carries user 2's
    /// motion to user 1 (forward d21, back d12), `waves[1]` user 1's to user 2.
    /// None for the other schemes. A constant delay applies every sample once and in
    /// order, so no wave is ever lost: the drift correction
    /// ([`super::scheme::wave_drift`]) is identically zero here, and these lines
    /// carry the waves only (the integrals would never be read).
    waves: Option<Box<[WaveChannel; 2]>>,
    /// The wave scheme under tick-domain jitter (behind a playout buffer): the waves
    /// travel with the velocity sample and are picked by the same
    /// [`TickJitter::source_tick`](super::jitter::TickJitter::source_tick). None
    /// otherwise (the constant-delay wave loop uses `waves`).
    wave_jit: Option<Box<WaveJitter>>,
    /// The TDPA scheme's ports and the `E_in` each side sends with its velocity
    /// ([`Scheme::Tdpa`]); None for the other schemes.
    tdpa: Option<Box<TdpaLoop>>,
    tick: u64,
}

/// The wave scheme's state in the offline loop under tick-domain jitter.
#[derive(Debug, Clone)]
struct WaveJitter {
    /// `sent[i]`: the waves and wave integrals user i sent with its velocity, by
    /// tick modulo the length (the indexing of [`LoopState`]'s velocity history).
    sent: [Vec<WaveSample>; 2],
    /// Each user's running integrals of the waves it sends.
    ints: [WaveIntegrals; 2],
    /// Each user's end for the partner's waves ([`WaveEnd`]: each sample at most
    /// once, and the drift correction).
    ends: [WaveEnd; 2],
}

/// The TDPA scheme's state in the offline loop.
#[derive(Debug, Clone)]
struct TdpaLoop {
    /// Each user's port energies.
    ports: [TdpaPort; 2],
    /// `lines[i]` delays the `E_in` user j sends with `X_j` for user i (J in axis 0),
    /// as `delays[i]` delays `X_j`.
    lines: [DelayLine; 2],
    /// With tick-domain jitter: each user's sent `E_in` by tick modulo the length
    /// (the same indexing as [`LoopState`]'s velocity history).
    history: [Vec<f64>; 2],
}

/// What one nominal tick produced.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TickOutput {
    /// User 1's row.
    pub user1: UserRow,
    /// User 2's row.
    pub user2: UserRow,
    /// The server's row.
    pub server: ServerRow,
}

/// A whole offline trajectory.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// User 1, one row per tick.
    pub user1: Vec<UserRow>,
    /// User 2, one row per tick.
    pub user2: Vec<UserRow>,
    /// Server, one row per tick.
    pub server: Vec<ServerRow>,
}

/// The cross path under tick-domain jitter (kept out of line so the common,
/// jitter-free tick stays tight): stores X₁, X₂ of tick `n` in the histories and
/// returns the samples each user applies and their ticks.
#[cold]
#[inline(never)]
fn jittered(
    history: &mut [Vec<[f64; 3]>; 2],
    j: &super::jitter::TickJitter,
    delays: [usize; 2],
    n: u64,
    x1: [f64; 3],
    x2: [f64; 3],
) -> ([f64; 3], [f64; 3], Option<u64>, Option<u64>) {
    let len = history[0].len() as u64;
    history[0][(n % len) as usize] = x1;
    history[1][(n % len) as usize] = x2;
    // Direction 0 carries X₂ to user 1, direction 1 X₁ to user 2.
    let (s1, _) = j.source_tick(0, delays[0], n);
    let (s2, _) = j.source_tick(1, delays[1], n);
    let pick = |h: &Vec<[f64; 3]>, s: Option<u64>| s.map_or([0.0; 3], |t| h[(t % len) as usize]);
    (pick(&history[1], s1), pick(&history[0], s2), s1, s2)
}

/// `a + b` per axis.
#[inline(always)]
fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Steps 2-3 of both users through the two wave channels: the senders' waves go out,
/// the receivers' couplings run on the arrived waves and their return waves go back.
/// Returns user 1's and user 2's receive results and the force each sender end adds
/// to its device's VE force (N).
#[inline(always)]
fn wave_tick(
    w: &mut [WaveChannel; 2],
    users: &mut [UserSide; 2],
    cfg: &LoopConfig,
    b: f64,
    x1: [f64; 3],
    x2: [f64; 3],
) -> (
    super::scheme::wave::WaveReceive,
    super::scheme::wave::WaveReceive,
    [[f64; 3]; 2],
) {
    // Channel 0 carries X_2 to user 1 (user 2 sends), channel 1 X_1 to user 2.
    let (u2, f2) = wave_send(b, x2, w[0].arrived_back());
    let (u1, f1) = wave_send(b, x1, w[1].arrived_back());
    let ui1 = w[0].push_fwd(u2);
    let ui2 = w[1].push_fwd(u1);
    let r1 = users[0].couple_wave(cfg, b, x1, ui1);
    let r2 = users[1].couple_wave(cfg, b, x2, ui2);
    w[0].push_back(r1.v);
    w[1].push_back(r2.v);
    // Each sender end's channel force acts on the sender's device (docs/schemes.md:
    // without it the channel's port is open and the wave reflects undamped).
    (r1, r2, [f1, f2])
}

/// What [`wave_jittered`] returns: per user the receive result, the sender-end force
/// (N), the source tick, whether the waves were zeroed and the drift corrections
/// `(δ_u, δ_v)` (√W).
type JitteredWaves = (
    [WaveReceive; 2],
    [[f64; 3]; 2],
    [Option<u64>; 2],
    [bool; 2],
    [([f64; 3], [f64; 3]); 2],
);

/// Both users' wave ends under tick-domain jitter at tick `n`: user i takes the
/// partner's waves of the sample [`TickJitter::source_tick`](super::jitter::TickJitter::source_tick)
/// picks (the forward wave `u_j` and the return wave `v_j` travel in one sample, as
/// the velocity does), through its [`WaveEnd`] (each sample at most once, the drift
/// correction); then as [`wave_tick`], and each user's sent waves and integrals go
/// into its history. Returns the receive results, the sender-end forces (N), the
/// source ticks, the zeroed flags and the corrections.
#[cold]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn wave_jittered(
    wj: &mut WaveJitter,
    users: &mut [UserSide; 2],
    cfg: &LoopConfig,
    j: &super::jitter::TickJitter,
    b: f64,
    n: u64,
    x1: [f64; 3],
    x2: [f64; 3],
) -> JitteredWaves {
    let len = wj.sent[0].len() as u64;
    let t = cfg.period_s;
    // Direction 0 carries user 2's sample to user 1, direction 1 user 1's to user 2.
    let src = [
        j.source_tick(0, cfg.delays[0], n).0,
        j.source_tick(1, cfg.delays[1], n).0,
    ];
    let pick = |h: &Vec<WaveSample>, s: Option<u64>| {
        s.map_or(WaveSample::default(), |t| h[(t % len) as usize])
    };
    let arrived = [0, 1].map(|i| wj.ends[i].take(t, src[i], &pick(&wj.sent[1 - i], src[i])));
    let x = [x1, x2];
    let mut r = [WaveReceive::default(); 2];
    let mut f = [[0.0; 3]; 2];
    let slot = (n % len) as usize;
    for i in 0..2 {
        let a = &arrived[i];
        let (u, fi) = wave_send(b, x[i], a.v);
        r[i] = users[i].couple_wave(cfg, b, x[i], a.u);
        f[i] = fi;
        wj.sent[i][slot] = wj.ints[i].send(t, u, r[i].v);
    }
    (
        r,
        f,
        src,
        arrived.map(|a| a.zeroed),
        arrived.map(|a| (a.du, a.dv)),
    )
}

/// Both users' TDPA step at tick `n`: each side sends its `E_in` with its velocity of
/// this tick (the energy through tick n − 1), and user i's observer takes the `E_in`
/// that came with the remote velocity it used (source tick `src[i]`, None: 0 J).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn tdpa_tick(
    tl: &mut TdpaLoop,
    cfg: &LoopConfig,
    (alpha_max, step_n): (f64, Option<f64>),
    n: u64,
    src: [Option<u64>; 2],
    c: [[f64; 3]; 2],
    x: [[f64; 3]; 2],
) -> [TdpaTick; 2] {
    let sent = [tl.ports[0].e_in_j, tl.ports[1].e_in_j];
    let arrived = if tl.history[0].is_empty() {
        [
            tl.lines[0].push([sent[1], 0.0, 0.0])[0],
            tl.lines[1].push([sent[0], 0.0, 0.0])[0],
        ]
    } else {
        let len = tl.history[0].len() as u64;
        tl.history[0][(n % len) as usize] = sent[0];
        tl.history[1][(n % len) as usize] = sent[1];
        let pick = |h: &Vec<f64>, s: Option<u64>| s.map_or(0.0, |t| h[(t % len) as usize]);
        [pick(&tl.history[1], src[0]), pick(&tl.history[0], src[1])]
    };
    [0, 1].map(|i| {
        tdpa_step(
            &mut tl.ports[i],
            cfg.period_s,
            alpha_max,
            step_n,
            arrived[i],
            c[i],
            x[i],
        )
    })
}

impl LoopState {
    /// Fresh loop at tick 0 with all states zero.
    pub fn new(cfg: &LoopConfig) -> Result<LoopState, ConfigError> {
        cfg.validate()?;
        let cross = cfg.cross_delays();
        let wave = matches!(cfg.scheme, Scheme::Wave { .. });
        Ok(LoopState {
            users: [UserSide::new(cfg, 0)?, UserSide::new(cfg, 1)?],
            ve: VeState::default(),
            // A wave loop relays waves, not X: its raw lines are empty.
            delays: if wave {
                [DelayLine::new(0), DelayLine::new(0)]
            } else {
                cross.map(DelayLine::new)
            },
            uplink: cfg.uplink.map(DelayLine::new),
            downlink: cfg.downlink.map(DelayLine::new),
            cross: cfg.cross_delays(),
            history: match &cfg.jitter {
                Some(j) => {
                    let len = j.history_ticks(cfg.delays[0].max(cfg.delays[1]));
                    [vec![[0.0; 3]; len], vec![[0.0; 3]; len]]
                }
                None => [Vec::new(), Vec::new()],
            },
            wave_jit: match (&cfg.jitter, wave) {
                (Some(j), true) => {
                    let len = j.history_ticks(cfg.delays[0].max(cfg.delays[1]));
                    Some(Box::new(WaveJitter {
                        sent: [
                            vec![WaveSample::default(); len],
                            vec![WaveSample::default(); len],
                        ],
                        ints: [WaveIntegrals::default(); 2],
                        ends: [WaveEnd::default(); 2],
                    }))
                }
                _ => None,
            },
            // Constant-delay wave channels (the jittered wave loop uses `wave_jit`).
            waves: (wave && cfg.jitter.is_none()).then(|| {
                Box::new([
                    WaveChannel::new(cross[0], cross[1]),
                    WaveChannel::new(cross[1], cross[0]),
                ])
            }),
            tdpa: matches!(cfg.scheme, Scheme::Tdpa { .. }).then(|| {
                let len = cfg
                    .jitter
                    .as_ref()
                    .map_or(0, |j| j.history_ticks(cfg.delays[0].max(cfg.delays[1])));
                Box::new(TdpaLoop {
                    ports: [TdpaPort::default(); 2],
                    lines: cross.map(DelayLine::new),
                    history: [vec![0.0; len], vec![0.0; len]],
                })
            }),
            tick: 0,
            cfg: cfg.clone(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &LoopConfig {
        &self.cfg
    }

    /// The next tick to run.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Runs one tick (steps 1 to 6 for both users) and advances.
    #[inline]
    pub fn step(&mut self) -> TickOutput {
        let mut out = TickOutput::default();
        self.step_into(&mut out);
        out
    }

    /// [`step`](Self::step) writing its rows into `out` in place (no intermediate
    /// copies of the ~0.5 kB of rows: the fast form for long runs). Every field of
    /// `out` is overwritten except the server row's relayed velocities (`x1`, `x2`,
    /// `x1_tick`, `x2_tick`, left as they are): they are the users' `X` of earlier
    /// ticks, which [`simulate`] fills from the user rows it keeps
    /// ([`super::relay::fill_lockstep_relay_row`]), off the per-tick path.
    #[inline]
    pub fn step_into(&mut self, out: &mut TickOutput) {
        let n = self.tick;
        let cfg = &self.cfg;
        let t = cfg.period_s;
        let x1 = self.users[0].velocity();
        let x2 = self.users[1].velocity();
        let lag = |d: usize| n.checked_sub(d as u64);
        // FLAG_WAVE_ZERO per user and the drift corrections (only the jittered wave
        // loop can miss a sample).
        let mut zeroed = [0u32; 2];
        let mut drift = [([0.0; 3], [0.0; 3]); 2];
        let (o1, y1, o2, y2, src1, src2, reflected) = if let Some(w) = self.waves.as_deref_mut() {
            let Scheme::Wave { b_ns_per_m: b } = cfg.scheme else {
                unreachable!("wave channels exist only for the wave scheme")
            };
            let r = wave_tick(w, &mut self.users, cfg, b, x1, x2);
            let src = (lag(self.cross[0]), lag(self.cross[1]));
            (r.0.o, r.0.y, r.1.o, r.1.y, src.0, src.1, Some(r.2))
        } else if let (Some(wj), Some(j)) = (self.wave_jit.as_deref_mut(), &cfg.jitter) {
            let Scheme::Wave { b_ns_per_m: b } = cfg.scheme else {
                unreachable!("wave state exists only for the wave scheme")
            };
            let (r, f, src, z, d) = wave_jittered(wj, &mut self.users, cfg, j, b, n, x1, x2);
            zeroed = z.map(|z| if z { FLAG_WAVE_ZERO } else { 0 });
            drift = d;
            (r[0].o, r[0].y, r[1].o, r[1].y, src[0], src[1], Some(f))
        } else {
            let (xj1, xj2, src1, src2) = match &cfg.jitter {
                None => (
                    self.delays[0].push(x2),
                    self.delays[1].push(x1),
                    lag(self.cross[0]),
                    lag(self.cross[1]),
                ),
                Some(j) => jittered(&mut self.history, j, cfg.delays, n, x1, x2),
            };
            let (o1, y1) = self.users[0].couple(cfg, x1, xj1);
            let (o2, y2) = self.users[1].couple(cfg, x2, xj2);
            (o1, y1, o2, y2, src1, src2, None)
        };
        let y1s = self.uplink[0].push(y1);
        let y2s = self.uplink[1].push(y2);
        let (c1s, c2s, v) = ve_step(&mut self.ve, &cfg.ve, t, y1s, y2s);
        let c1 = self.downlink[0].push(c1s);
        let c2 = self.downlink[1].push(c2s);
        let (f1, f2, td) = match self.tdpa.as_deref_mut() {
            // Raw passes C untouched (adding a zero would turn a −0.0 into +0.0 and
            // change the default loop's bits).
            None => match reflected {
                Some(r) => (add(c1, r[0]), add(c2, r[1]), [TdpaTick::default(); 2]),
                None => (c1, c2, [TdpaTick::default(); 2]),
            },
            Some(tl) => {
                let Some(params) = cfg.scheme.tdpa_params() else {
                    unreachable!("TDPA state exists only for the TDPA scheme")
                };
                let td = tdpa_tick(tl, cfg, params, n, [src1, src2], [c1, c2], [x1, x2]);
                (td[0].force_n, td[1].force_n, td)
            }
        };
        let a1 = self.users[0].actuate(cfg, n, f1);
        let a2 = self.users[1].actuate(cfg, n, f2);
        self.tick += 1;
        let t_s = n as f64 * t;
        let u = &mut out.user1;
        u.tick = n;
        u.t_s = t_s;
        u.r = a1.r;
        u.x = x1;
        u.o = o1;
        u.y = y1;
        u.c = c1;
        u.xj_tick = src1;
        u.c_tick = n.checked_sub(cfg.downlink[0] as u64);
        u.late_us = 0.0;
        u.flags = a1.flags | zeroed[0];
        u.po_energy_j = a1.po_energy_j;
        u.f = a1.force_n;
        u.alpha_ns_per_m = td[0].alpha_ns_per_m;
        u.tdpa_w_j = td[0].observer_j;
        (u.wave_du, u.wave_dv) = drift[0];
        let u = &mut out.user2;
        u.tick = n;
        u.t_s = t_s;
        u.r = a2.r;
        u.x = x2;
        u.o = o2;
        u.y = y2;
        u.c = c2;
        u.xj_tick = src2;
        u.c_tick = n.checked_sub(cfg.downlink[1] as u64);
        u.late_us = 0.0;
        u.flags = a2.flags | zeroed[1];
        u.po_energy_j = a2.po_energy_j;
        u.f = a2.force_n;
        u.alpha_ns_per_m = td[1].alpha_ns_per_m;
        u.tdpa_w_j = td[1].observer_j;
        (u.wave_du, u.wave_dv) = drift[1];
        let sv = &mut out.server;
        sv.tick = n;
        sv.t_s = t_s;
        sv.y1 = y1s;
        sv.y2 = y2s;
        sv.v = v;
        sv.c1 = c1s;
        sv.y1_tick = n.checked_sub(cfg.uplink[0] as u64);
        sv.y2_tick = n.checked_sub(cfg.uplink[1] as u64);
        sv.flags = 0;
    }

    /// Flattens the loop state of axis `axis` (linear plants only) in the order:
    /// plant 1, plant 2, Y₁[n−1], O₁[n−1], Y₂[n−1], O₂[n−1], V[n−1], e[n−1],
    /// delay line 1 (oldest first), delay line 2, uplink 1, uplink 2, downlink 1,
    /// downlink 2 (the last four empty without force-path delays), then for the wave
    /// scheme the `u` and `v` lines of wave channel 0 and of wave channel 1 (the
    /// raw delay lines are then empty). Returns None for nonlinear devices.
    ///
    /// The wave integrals and the drift correction's state (`Û`, what is owed, the
    /// reservoir) are not in it, like TDPA's controller while inactive: the
    /// prediction covers the loop at a constant delay, on which no sample is missed
    /// and the correction is exactly zero (the constant-delay path does not run
    /// it), so they do not act on the probed map; as integrators (eigenvalues at
    /// z = 1) under a nonlinear cap they would only make the probed map marginal.
    pub fn state_vector(&self, axis: usize) -> Option<Vec<f64>> {
        let mut v = Vec::new();
        for u in &self.users {
            match u.device() {
                AnyDevice::Linear(l) => v.extend_from_slice(l.axis(axis)?.state()),
                AnyDevice::Nonlinear(_) => return None,
            }
        }
        for c in self.users.iter().map(|u| u.coupling_state()) {
            v.push(c.y_prev[axis]);
            v.push(c.o_prev[axis]);
        }
        v.push(self.ve.v_prev[axis]);
        v.push(self.ve.e_prev[axis]);
        for d in self.delays.iter().chain(&self.uplink).chain(&self.downlink) {
            v.extend(d.contents().iter().map(|s| s[axis]));
        }
        for w in self.waves.iter().flat_map(|w| w.iter()) {
            for d in [&w.fwd, &w.back] {
                v.extend(d.contents().iter().map(|s| s[axis]));
            }
        }
        Some(v)
    }

    /// Inverse of [`LoopState::state_vector`]. Returns None on a length mismatch or a
    /// nonlinear device.
    pub fn set_state_vector(&mut self, axis: usize, v: &[f64]) -> Option<()> {
        let mut i = 0;
        for u in &mut self.users {
            match u.device_mut() {
                AnyDevice::Linear(l) => {
                    let p = l.axis_mut(axis)?;
                    let n = p.order();
                    p.set_state(v.get(i..i + n)?);
                    i += n;
                }
                AnyDevice::Nonlinear(_) => return None,
            }
            u.resample();
        }
        for u in &mut self.users {
            let c = u.coupling_state_mut();
            c.y_prev[axis] = *v.get(i)?;
            c.o_prev[axis] = *v.get(i + 1)?;
            i += 2;
        }
        self.ve.v_prev[axis] = *v.get(i)?;
        self.ve.e_prev[axis] = *v.get(i + 1)?;
        i += 2;
        for d in self
            .delays
            .iter_mut()
            .chain(&mut self.uplink)
            .chain(&mut self.downlink)
        {
            let mut c = d.contents();
            for s in c.iter_mut() {
                s[axis] = *v.get(i)?;
                i += 1;
            }
            d.set_contents(&c);
        }
        for w in self.waves.iter_mut().flat_map(|w| w.iter_mut()) {
            for d in [&mut w.fwd, &mut w.back] {
                let mut c = d.contents();
                for s in c.iter_mut() {
                    s[axis] = *v.get(i)?;
                    i += 1;
                }
                d.set_contents(&c);
            }
        }
        (i == v.len()).then_some(())
    }
}

/// Runs `ticks` nominal ticks from rest and returns every row.
pub fn simulate(cfg: &LoopConfig, ticks: u64) -> Result<Trajectory, ConfigError> {
    let mut s = LoopState::new(cfg)?;
    let cap = usize::try_from(ticks).unwrap_or(usize::MAX).min(1 << 24);
    let mut tr = Trajectory {
        user1: Vec::with_capacity(cap),
        user2: Vec::with_capacity(cap),
        server: Vec::with_capacity(cap),
    };
    let mut o = TickOutput::default();
    for _ in 0..ticks {
        s.step_into(&mut o);
        tr.user1.push(o.user1);
        tr.user2.push(o.user2);
        tr.server.push(o.server);
        // The relay of this VE tick, while its rows are in cache.
        if let Some(row) = tr.server.last_mut() {
            super::relay::fill_lockstep_relay_row(cfg, row, &tr.user1, &tr.user2);
        }
    }
    Ok(tr)
}
