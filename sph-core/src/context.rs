//! What a solver or model sees: the state of one step, or of initialisation.

use crate::boundary::Boundary;
use crate::fluid::Fluid;
use crate::kernel::CubicSpline;
use crate::neighbors::Neighborhood;
use crate::pair_sums::PairSums;
use crate::real::{Real, Vec3};

/// The state handed to [`crate::PressureSolver`] and [`crate::TurbulenceModel`] during a step.
///
/// `fluid.velocities` holds `u(n)` up to the velocity prediction, then `u_bar = u(n) + dt a`
/// during the projection, then `u(n+1)`. `fluid.accelerations` holds the non-pressure
/// accelerations of this step once they are computed. `fluid.vorticity` holds the curl of the
/// state the step started from, on this step's pair lists ([`Fluid::vorticity`]).
#[derive(Debug)]
pub struct StepContext<'a> {
    /// The fluid.
    pub fluid: &'a mut Fluid,
    /// The boundary particles (positions, velocities, Akinci volumes).
    pub boundary: &'a Boundary,
    /// Pair lists with cached kernel values and gradients, current for the positions.
    pub neighbors: &'a Neighborhood,
    /// The kernel.
    pub kernel: &'a CubicSpline,
    /// The [`PairSums`] of the state the step starts from (the pair lists and `u(n)`), when
    /// the caller measured them; `None` leaves a solver to take its own sums. They stay those
    /// of `u(n)` through the step: read the velocity sums only before the velocities change.
    /// The gradient sums depend on the positions and pair lists alone, which do not change
    /// before the advance, so they hold for the whole step. `Some` also says that
    /// `fluid.vorticity` is the step's starting curl, measured in the same pass
    /// ([`crate::pair_sums::measure_vorticity_and_pair_sums`]); with `None` a model must not
    /// take it for that (sph-turbulence's vorticity loss then measures the curl itself).
    pub pair_sums: Option<&'a PairSums>,
    /// The time step (s): the previous step's during `prepare` and `correct_divergence`, this
    /// step's from the time-step choice on.
    pub dt: Real,
    /// The simulated time at the start of the step (s).
    pub time_s: Real,
    /// The step number (0 for the first).
    pub step: u64,
    /// Gravity (m/s^2).
    pub gravity_m_s2: Vec3,
    /// Kinematic viscosity of Eq. (8) (m^2/s).
    pub viscosity_m2_s: Real,
}

/// The state handed to `init` once, before the first step; neighbours and densities are
/// current.
#[derive(Debug)]
pub struct InitContext<'a> {
    /// The fluid (register per-particle fields here).
    pub fluid: &'a mut Fluid,
    /// The boundary particles.
    pub boundary: &'a Boundary,
    /// Pair lists, current.
    pub neighbors: &'a Neighborhood,
    /// The kernel.
    pub kernel: &'a CubicSpline,
    /// The scene's seed, for models that draw random numbers and have no seed of their own.
    pub seed: u64,
    /// The scene's speed scale (m/s, [`Simulation::reference_speed_m_s`](crate::Simulation::reference_speed_m_s)):
    /// the fall speed `sqrt(2 |g| H)`, the fastest initial particle, emitter or boundary point.
    pub reference_speed_m_s: Real,
}
