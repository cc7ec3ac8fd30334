//! The scheme on the cross path (issue #12): the thesis's raw velocity relay, a
//! wave-variable channel, or the time-domain passivity approach on the raw relay.
//! The equations, the discretisation and where each end's force goes are in
//! `docs/schemes.md`; [`wave`] and [`tdpa`] hold the per-tick code, which the offline
//! loop, the replay and the networked client/server all run.

pub mod tdpa;
pub mod wave;
pub mod wave_drift;

use serde::{Deserialize, Serialize};

/// Wave impedance b, N·s/m, for a coupling without a damper (be ≤ 0, where
/// [`matched_wave_b`] has nothing to match): the designed coupling damper of the
/// real-time loop, be = 33 N·s/m.
pub const DEFAULT_WAVE_B_NS_PER_M: f64 = 33.0;

/// The default wave impedance for a coupling with damper `be_ns_per_m`: b = be, so
/// that the receiving end is matched to the coupling's damper at high frequency
/// (Niemeyer & Slotine 2004, impedance matching); [`DEFAULT_WAVE_B_NS_PER_M`] when
/// be is not positive. Why not one constant: the channel's sender-end force is the
/// damper `b·X_j` on the device, and a b far above the coupling's be rings. Measured
/// (`predict --scheme wave --delay 50`, which designs Ke = 50 N/m, be = 6.5 N·s/m):
/// with b = 33 the loop is unstable (ρ = 1.00406, a pole at 2484 rad/s), with
/// b = be = 6.5 stable (ρ = 0.99897; the same coupling and b at d = 1 and d = 200:
/// 0.99900 and 0.99911).
pub fn matched_wave_b(be_ns_per_m: f64) -> f64 {
    if be_ns_per_m.is_finite() && be_ns_per_m > 0.0 {
        be_ns_per_m
    } else {
        DEFAULT_WAVE_B_NS_PER_M
    }
}

/// Default upper bound of the TDPA passivity controller's damper α, N·s/m. It acts
/// for single ticks (α is recomputed every tick); at 1e4 the observer of the
/// `run` design stays within 2e-5 J of zero at d = 33 and d = 50
/// (`docs/schemes.md`), where 100 N·s/m let it fall to −18 J at d = 50.
pub const DEFAULT_TDPA_ALPHA_MAX_NS_PER_M: f64 = 1e4;

/// The largest change of the TDPA passivity controller's force per tick and axis
/// with [`TdpaController::RateBounded`], N: the force watchdog's default step bound
/// ([`crate::netloop::watchdog::DEFAULT_MAX_STEP_N`]), so that the damper is never a
/// larger step at the hand than the watchdog's own fade and return.
pub const TDPA_PC_STEP_N: f64 = crate::netloop::watchdog::DEFAULT_MAX_STEP_N;

/// How the TDPA passivity controller applies its damper (`docs/schemes.md`, TDPA).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum TdpaController {
    /// Hannaford & Ryu 2002 as published: the whole deficit is dissipated on the tick
    /// it appears (`α = −W/(T·|X|²)`), so the damper's force steps on and off in one
    /// tick (1.8 N steps at the hand on `run`'s design at d = 1).
    Instant,
    /// The damper's force moves toward `α·X` by at most [`TDPA_PC_STEP_N`] per tick
    /// and axis: a deficit is dissipated over several ticks and the shortfall stays
    /// in the observer `W` until it is (Ryu, Kwon & Hannaford 2004 bound the
    /// controller's force for the same reason). The default.
    #[default]
    RateBounded,
}

impl TdpaController {
    /// `instant` or `bounded`.
    pub fn name(&self) -> &'static str {
        match self {
            TdpaController::Instant => "instant",
            TdpaController::RateBounded => "bounded",
        }
    }

    /// `instant` or `bounded`; None for any other name.
    pub fn parse(name: &str) -> Option<TdpaController> {
        match name {
            "instant" => Some(TdpaController::Instant),
            "bounded" => Some(TdpaController::RateBounded),
            _ => None,
        }
    }

    /// The step bound of the controller's force per tick, N (None: unbounded).
    pub fn step_n(&self) -> Option<f64> {
        match self {
            TdpaController::Instant => None,
            TdpaController::RateBounded => Some(TDPA_PC_STEP_N),
        }
    }
}

/// Which scheme runs on the cross path.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum Scheme {
    /// The thesis's loop: `X_j[n−d]` relayed as is (the default, bit for bit today's).
    #[default]
    Raw,
    /// A wave-variable channel of impedance `b_ns_per_m` (N·s/m) in each direction.
    Wave {
        /// Wave impedance b, N·s/m (> 0).
        b_ns_per_m: f64,
    },
    /// The raw relay with a time-domain passivity observer and controller at each
    /// user's device port.
    Tdpa {
        /// Upper bound of the controller's damper α, N·s/m (> 0).
        alpha_max_ns_per_m: f64,
        /// How the damper is applied: at once or under a force-rate bound.
        controller: TdpaController,
    },
}

/// Why a scheme was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SchemeError {
    /// A parameter that must be finite and positive is not.
    #[error("{name} must be finite and > 0 (got {value})")]
    NotPositive {
        /// The parameter and its unit.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A wave channel needs at least one tick of delay in each direction: at zero
    /// delay the two ends' wave equations form an algebraic loop across the channel.
    #[error(
        "the wave scheme needs a cross-path delay of at least 1 tick in each direction (got {0:?})"
    )]
    WaveZeroDelay([usize; 2]),
    /// The wave scheme with tick-domain jitter and hold-last: the delay varies, so
    /// wave samples are repeated or skipped, and neither the channel's passivity proof
    /// nor the Jury prediction at one delay covers that loop.
    #[error(
        "the wave scheme with tick-domain jitter needs a playout buffer (--playout D with D >= d + Jmax): \
         with hold-last the delay varies, and neither the wave channel's passivity proof (a constant delay) \
         nor the prediction at one delay covers it"
    )]
    WaveHoldLast,
    /// The wave scheme behind a playout buffer too short for the jitter: samples can
    /// miss the buffer, so the delay is not the constant D the prediction is made at.
    #[error(
        "the wave scheme behind a playout buffer of D = {playout} ticks needs D >= d + Jmax = {needed} ticks: \
         a shorter buffer lets samples miss it, so the delay is not the constant D that the channel's \
         passivity proof and the prediction at d = D need"
    )]
    WavePlayoutTooShort {
        /// D, ticks.
        playout: u32,
        /// d + Jmax, ticks.
        needed: usize,
    },
    /// A name not known to [`Scheme::parse`].
    #[error("unknown scheme {0:?} (raw, wave or tdpa)")]
    Unknown(String),
}

impl Scheme {
    /// The scheme's name: `raw`, `wave` or `tdpa`.
    pub fn name(&self) -> &'static str {
        match self {
            Scheme::Raw => "raw",
            Scheme::Wave { .. } => "wave",
            Scheme::Tdpa { .. } => "tdpa",
        }
    }

    /// `raw`, `wave` or `tdpa` with the given wave impedance (N·s/m), TDPA bound
    /// (N·s/m) and TDPA controller.
    pub fn parse(
        name: &str,
        wave_b: f64,
        alpha_max: f64,
        controller: TdpaController,
    ) -> Result<Scheme, SchemeError> {
        let s = match name {
            "raw" => Scheme::Raw,
            "wave" => Scheme::Wave { b_ns_per_m: wave_b },
            "tdpa" => Scheme::Tdpa {
                alpha_max_ns_per_m: alpha_max,
                controller,
            },
            other => return Err(SchemeError::Unknown(other.to_string())),
        };
        Ok(s)
    }

    /// TDPA's α bound (N·s/m) and controller force step (N per tick, None:
    /// unbounded); None for the other schemes.
    pub fn tdpa_params(&self) -> Option<(f64, Option<f64>)> {
        match *self {
            Scheme::Tdpa {
                alpha_max_ns_per_m,
                controller,
            } => Some((alpha_max_ns_per_m, controller.step_n())),
            _ => None,
        }
    }

    /// A one-line description with the parameters and units.
    pub fn describe(&self) -> String {
        match self {
            Scheme::Raw => "raw".into(),
            Scheme::Wave { b_ns_per_m } => format!("wave (b = {b_ns_per_m} N·s/m)"),
            Scheme::Tdpa {
                alpha_max_ns_per_m,
                controller: TdpaController::Instant,
            } => format!("tdpa (alpha <= {alpha_max_ns_per_m} N·s/m, instant controller)"),
            Scheme::Tdpa {
                alpha_max_ns_per_m,
                controller: TdpaController::RateBounded,
            } => format!(
                "tdpa (alpha <= {alpha_max_ns_per_m} N·s/m, controller force step <= {TDPA_PC_STEP_N} N/tick)"
            ),
        }
    }

    /// Checks the parameters against the loop's cross delays `[d21, d12]` (ticks, with
    /// any uplink/downlink delays), its nominal `delays` (ticks) and its tick-domain
    /// jitter. The wave scheme takes jitter only behind a playout buffer that makes
    /// the delay constant (D ≥ d + Jmax for both directions).
    pub fn validate(
        &self,
        cross: [usize; 2],
        delays: [usize; 2],
        jitter: Option<&super::jitter::TickJitter>,
    ) -> Result<(), SchemeError> {
        let pos = |v: f64, name: &'static str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SchemeError::NotPositive { name, value: v })
            }
        };
        match *self {
            Scheme::Raw => Ok(()),
            Scheme::Wave { b_ns_per_m } => {
                pos(b_ns_per_m, "wave impedance b (N·s/m)")?;
                if b_ns_per_m > crate::netloop::config::GAIN_RANGE.1 {
                    return Err(SchemeError::NotPositive {
                        name: "wave impedance b (N·s/m, at most 1e9)",
                        value: b_ns_per_m,
                    });
                }
                if cross.contains(&0) {
                    return Err(SchemeError::WaveZeroDelay(cross));
                }
                // Uplink/downlink delays lengthen the cross path (`cross`), which is
                // the channel's delay; the force path itself is outside the channel.
                match jitter.map(|j| (j.policy, j.dist.max_ticks())) {
                    None => Ok(()),
                    Some((super::jitter::JitterPolicy::HoldLast, _)) => {
                        Err(SchemeError::WaveHoldLast)
                    }
                    Some((super::jitter::JitterPolicy::Playout { delay_ticks }, jmax)) => {
                        let needed = delays.iter().max().copied().unwrap_or(0) + jmax as usize;
                        if (delay_ticks as usize) < needed {
                            Err(SchemeError::WavePlayoutTooShort {
                                playout: delay_ticks,
                                needed,
                            })
                        } else {
                            Ok(())
                        }
                    }
                }
            }
            Scheme::Tdpa {
                alpha_max_ns_per_m, ..
            } => pos(alpha_max_ns_per_m, "TDPA alpha bound (N·s/m)"),
        }
    }
}
