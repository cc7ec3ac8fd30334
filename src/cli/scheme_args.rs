//! `--scheme raw|wave|tdpa` with `--wave-b` and `--tdpa-alpha-max`: the cross-path
//! scheme (issue #12, `docs/schemes.md`), part of the shared loop flags.

use anyhow::{Context, Result};
use clap::Args;
use sim::netloop::scheme::{
    matched_wave_b, Scheme, TdpaController, DEFAULT_TDPA_ALPHA_MAX_NS_PER_M,
};

/// The TDPA controller named by `--tdpa-controller` (`bounded`, `instant`; None: the
/// default, bounded).
pub fn tdpa_controller(name: Option<&str>) -> Result<TdpaController> {
    match name {
        None => Ok(TdpaController::default()),
        Some(c) => TdpaController::parse(c).with_context(|| {
            format!("--tdpa-controller: unknown controller {c:?} (expected bounded or instant)")
        }),
    }
}

/// The scheme flags.
#[derive(Debug, Clone, Default, Args)]
pub struct SchemeArgs {
    /// Cross-path scheme: raw (the thesis's velocity relay), wave (wave variables)
    /// or tdpa (time-domain passivity at each device port) [default: raw].
    #[arg(long)]
    pub scheme: Option<String>,
    /// Wave impedance b, N·s/m (`--scheme wave`) [default: the coupling's be,
    /// impedance matching; 33 if be is 0].
    #[arg(long, allow_negative_numbers = true)]
    pub wave_b: Option<f64>,
    /// Upper bound of the TDPA controller's damper α, N·s/m (`--scheme tdpa`)
    /// [default: 1e4].
    #[arg(long, allow_negative_numbers = true)]
    pub tdpa_alpha_max: Option<f64>,
    /// How the TDPA controller applies its damper (`--scheme tdpa`): bounded (its
    /// force moves by at most 0.1 N per tick, the deficit dissipated over several
    /// ticks) or instant (the whole deficit on one tick, as published) [default:
    /// bounded].
    #[arg(long)]
    pub tdpa_controller: Option<String>,
}

impl SchemeArgs {
    /// The flags given.
    pub fn given(&self) -> Vec<&'static str> {
        [
            ("--scheme", self.scheme.is_some()),
            ("--wave-b", self.wave_b.is_some()),
            ("--tdpa-alpha-max", self.tdpa_alpha_max.is_some()),
            ("--tdpa-controller", self.tdpa_controller.is_some()),
        ]
        .into_iter()
        .filter_map(|(f, on)| on.then_some(f))
        .collect()
    }

    /// The scheme for a loop whose coupling damper is `be_ns_per_m` (the default wave
    /// impedance is matched to it, `matched_wave_b`); its parameters are checked
    /// against the loop by `LoopConfig::validate`. A parameter of another scheme is
    /// refused.
    pub fn resolve(&self, be_ns_per_m: f64) -> Result<Scheme> {
        let name = self.scheme.as_deref().unwrap_or("raw");
        let controller = tdpa_controller(self.tdpa_controller.as_deref())?;
        let s = Scheme::parse(
            name,
            self.wave_b.unwrap_or_else(|| matched_wave_b(be_ns_per_m)),
            self.tdpa_alpha_max
                .unwrap_or(DEFAULT_TDPA_ALPHA_MAX_NS_PER_M),
            controller,
        )
        .context("--scheme")?;
        anyhow::ensure!(
            self.wave_b.is_none() || matches!(s, Scheme::Wave { .. }),
            "--wave-b is a parameter of --scheme wave (the scheme is {})",
            s.name()
        );
        anyhow::ensure!(
            self.tdpa_alpha_max.is_none() || matches!(s, Scheme::Tdpa { .. }),
            "--tdpa-alpha-max is a parameter of --scheme tdpa (the scheme is {})",
            s.name()
        );
        anyhow::ensure!(
            self.tdpa_controller.is_none() || matches!(s, Scheme::Tdpa { .. }),
            "--tdpa-controller is a parameter of --scheme tdpa (the scheme is {})",
            s.name()
        );
        Ok(s)
    }
}

/// `s` as command-line flags (none for raw).
pub fn scheme_flags(s: &Scheme) -> Vec<String> {
    match s {
        Scheme::Raw => Vec::new(),
        Scheme::Wave { b_ns_per_m } => {
            vec!["--scheme=wave".into(), format!("--wave-b={b_ns_per_m}")]
        }
        Scheme::Tdpa {
            alpha_max_ns_per_m,
            controller,
        } => vec![
            "--scheme=tdpa".into(),
            format!("--tdpa-alpha-max={alpha_max_ns_per_m}"),
            format!("--tdpa-controller={}", controller.name()),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wave(b: Option<f64>) -> SchemeArgs {
        SchemeArgs {
            scheme: Some("wave".into()),
            wave_b: b,
            ..SchemeArgs::default()
        }
    }

    #[test]
    fn the_default_wave_impedance_is_the_couplings_damper() {
        // Matched to be, so it differs with be (not a constant) ...
        assert_eq!(
            wave(None).resolve(6.5).unwrap(),
            Scheme::Wave { b_ns_per_m: 6.5 }
        );
        assert_eq!(
            wave(None).resolve(33.0).unwrap(),
            Scheme::Wave { b_ns_per_m: 33.0 }
        );
        // ... a coupling without a damper gets the constant, and a given --wave-b wins.
        assert_eq!(
            wave(None).resolve(0.0).unwrap(),
            Scheme::Wave {
                b_ns_per_m: sim::netloop::scheme::DEFAULT_WAVE_B_NS_PER_M
            }
        );
        assert_eq!(
            wave(Some(20.0)).resolve(6.5).unwrap(),
            Scheme::Wave { b_ns_per_m: 20.0 }
        );
        // The other schemes do not take it.
        let raw = SchemeArgs::default().resolve(6.5).unwrap();
        assert_eq!(raw, Scheme::Raw);
    }
}
