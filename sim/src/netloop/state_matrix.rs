//! The closed-loop state matrix of the per-tick code itself, obtained by probing:
//! column k is one tick of [`LoopState::step`] from the k-th unit state with zero
//! human force and no clamp. Its eigenvalues are the loop's poles, so the prediction
//! is computed from the very code that runs.
//!
//! For a linear loop its eigenvalues are the roots of
//! [`super::charpoly::char_poly_general`] plus two structural eigenvalues at z = 1
//! and zeros from redundant delay states (see [`super::charpoly`]).

use super::config::{ConfigError, ForceProfile, LoopConfig};
use super::offline::LoopState;
use nalgebra::{Complex, DMatrix};

/// Builds the state matrix of axis `axis` (index 0..3). Returns None for a nonlinear
/// device or an inactive axis.
pub fn state_matrix(cfg: &LoopConfig, axis: usize) -> Result<Option<DMatrix<f64>>, ConfigError> {
    let mut c = cfg.clone();
    c.profiles = [
        ForceProfile::Step {
            amplitude_n: 0.0,
            start_tick: 0,
        },
        ForceProfile::Step {
            amplitude_n: 0.0,
            start_tick: 0,
        },
    ];
    c.force_limit_n = None;
    let proto = LoopState::new(&c)?;
    let Some(v0) = proto.state_vector(axis) else {
        return Ok(None);
    };
    let n = v0.len();
    let mut a = DMatrix::zeros(n, n);
    for k in 0..n {
        let mut s = proto.clone();
        let mut e = vec![0.0; n];
        e[k] = 1.0;
        if s.set_state_vector(axis, &e).is_none() {
            return Ok(None);
        }
        s.step();
        let col = s.state_vector(axis).unwrap_or_default();
        for (i, v) in col.iter().enumerate() {
            a[(i, k)] = *v;
        }
    }
    Ok(Some(a))
}

/// Eigenvalues of [`state_matrix`].
pub fn state_eigenvalues(
    cfg: &LoopConfig,
    axis: usize,
) -> Result<Option<Vec<Complex<f64>>>, ConfigError> {
    Ok(state_matrix(cfg, axis)?.map(|a| crate::lti::eig::eigenvalues(&a)))
}
