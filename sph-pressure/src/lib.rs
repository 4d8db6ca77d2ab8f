//! # sph-pressure
//!
//! The incompressibility solvers of the workspace, each behind sph-core's
//! [`PressureSolver`](sph_core::PressureSolver) trait:
//!
//! - [`WcsphSolver`]: weakly compressible SPH with the Tait equation of state (Becker and
//!   Teschner 2007; docs/methods.md section 4);
//! - [`IisphSolver`]: implicit incompressible SPH, relaxed Jacobi on the pressure Poisson
//!   equation (Ihmsen et al. 2014; docs/methods.md section 5);
//! - [`DfsphSolver`]: divergence-free SPH, a divergence solve at the start of the step and a
//!   constant-density solve after the velocity prediction (Bender and Koschier 2015, 2017;
//!   docs/methods.md section 6, the robust form).
//!
//! ## Conventions shared by the solvers
//!
//! - `∇W_ij = grad_i W(x_i - x_j)` is read from the cached pair lists of
//!   [`Neighborhood`](sph_core::Neighborhood); boundary particles enter with their Akinci
//!   volumes `V_b`, and the pressure acceleration they exert is one-sided (the boundary has no
//!   pressure of its own), except WCSPH's mirrored term.
//! - Inside the implicit solvers the neighbour volume is the **rest** volume
//!   `V0 = m / rho0`, as in SPlisHSPlasH. With it the advected density
//!   `rho_adv_i = rho_i / rho0 + dt sum_j V0 v_ij . ∇W_ij + dt sum_b V_b (v_i - v_b) . ∇W_ib`
//!   is exactly the first-order Taylor expansion of the summation density
//!   `rho_i = m W(0) + sum_j m W_ij + sum_b rho0 V_b W_ib` along the velocities, so the
//!   density error a solver predicts is the density error the next step measures (up to
//!   terms of order `(dt |v_ij| / h)^2`).
//! - Every solver keeps the state it warm-starts from as named fluid fields (registered in
//!   `init`, so that it follows reorders and removals) and fills a scalar field named
//!   [`PRESSURE_FIELD`] with the physical pressure in Pa (`p = rho0 |g| depth` in a
//!   hydrostatic tank). Scratch buffers live in the solvers and are resized, not reallocated,
//!   each step: a step allocates nothing once the particle count has been reached.
//! - Error averages use sph-core's deterministic reductions: results are bit-identical for
//!   any thread count.
//! - A solver never panics on a diverging state; it reports its iterations, final error,
//!   tolerance and whether it converged in a [`SolveReport`](sph_core::SolveReport) every
//!   step, and the simulation checks finiteness.

#![cfg_attr(feature = "f64", allow(clippy::unnecessary_cast))]

mod advection;
pub mod dfsph;
pub mod iisph;
mod iteration;
mod validate;
pub mod wcsph;

pub use dfsph::{DfsphParams, DfsphSolver};
pub use iisph::{IisphParams, IisphSolver};
pub use wcsph::{WcsphParams, WcsphSolver};

/// The name of the scalar fluid field every solver fills with the physical pressure (Pa).
pub const PRESSURE_FIELD: &str = "pressure";

#[cfg(test)]
pub(crate) mod test_support;
