//! Linear time-invariant toolkit: polynomials, transfer functions, state space,
//! discretization and polynomial roots. No I/O, no clocks.

pub mod c2d;
pub mod eig;
pub mod poly;
pub mod ss;
pub mod tf;

pub use c2d::{
    c2d_backward, c2d_tustin, c2d_zoh, c2d_zoh_factored, foh_ss, zoh_ss, FactoredZoh, FohSs, ZohSs,
};
pub use poly::{max_modulus, Poly};
pub use ss::Ss;
pub use tf::{Domain, Tf};
