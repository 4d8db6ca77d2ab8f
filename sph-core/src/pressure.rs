//! The pressure-solver plugin trait.

use crate::context::{InitContext, StepContext};
use crate::error::SimError;
use crate::real::Real;

/// What one solve did: its iterations and final error.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SolveReport {
    /// Iterations done (0 when the stage does nothing).
    pub iterations: u32,
    /// The final error of the stage, in percent (density: average compression relative to
    /// rho0; divergence: average positive density change rate times dt relative to rho0).
    pub error_percent: Real,
    /// The stage's tolerance, in percent.
    pub tolerance_percent: Real,
    /// Whether the error met the tolerance before the iteration limit.
    pub converged: bool,
}

impl SolveReport {
    /// The report of a stage that does nothing.
    pub fn none() -> Self {
        Self {
            converged: true,
            ..Self::default()
        }
    }
}

/// An incompressibility solver (DFSPH, IISPH, WCSPH, or a downstream one).
///
/// The simulation calls, each step: [`prepare`](Self::prepare) with current densities,
/// [`correct_divergence`](Self::correct_divergence) on `u(n)`, and after the non-pressure
/// accelerations and the velocity prediction, [`project`](Self::project), which turns
/// `u_bar = u(n) + dt a` into the velocity of the next step (it applies the pressure
/// acceleration to `fluid.velocities`). Solver state that must persist per particle (warm
/// starts) is registered as a field on the fluid in [`init`](Self::init), so that it follows
/// reordering and removal.
pub trait PressureSolver: Send + std::fmt::Debug {
    /// The solver's registry name (`dfsph`, `iisph`, `wcsph`, ...).
    fn name(&self) -> &'static str;

    /// Once, before the first step.
    fn init(&mut self, _ctx: &mut InitContext<'_>) -> Result<(), SimError> {
        Ok(())
    }

    /// Per-step precomputation on current densities (DFSPH's factors).
    fn prepare(&mut self, _ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        Ok(())
    }

    /// The divergence-free solve on `u(n)` (DFSPH); nothing by default.
    fn correct_divergence(&mut self, _ctx: &mut StepContext<'_>) -> Result<SolveReport, SimError> {
        Ok(SolveReport::none())
    }

    /// A solver's own upper bound on the time step (WCSPH's acoustic limit), in seconds.
    fn max_time_step_s(&self, _ctx: &StepContext<'_>) -> Option<Real> {
        None
    }

    /// Makes the predicted velocities incompressible and applies the pressure acceleration.
    fn project(&mut self, ctx: &mut StepContext<'_>) -> Result<SolveReport, SimError>;

    /// Writes the state the solver keeps from one step to the next outside the fluid's
    /// registered fields (which checkpoints carry with the fluid): random-number generators,
    /// sample sets, step counters. A checkpoint stores the bytes; after a resume
    /// [`restore_state`](Self::restore_state) reads them into a solver built from the same
    /// parameters, and the run continues bit for bit. Solvers whose warm starts are registered fields keep the default,
    /// which writes nothing.
    fn save_state(&self, _out: &mut crate::StateWriter) -> Result<(), SimError> {
        Ok(())
    }

    /// Reads what [`save_state`](Self::save_state) wrote, after [`init`](Self::init) on the
    /// restored fluid; bytes left unread make the resume fail with
    /// [`SimError::Checkpoint`].
    fn restore_state(&mut self, _state: &mut crate::StateReader<'_>) -> Result<(), SimError> {
        Ok(())
    }
}

/// No pressure at all: `project` leaves the predicted velocities as they are, so the fluid
/// moves under its non-pressure accelerations only (free fall, or exact streaming without
/// gravity). The pressure counterpart of [`crate::NoTurbulence`], for tests of the step's own
/// mechanics (boundaries, removal, emission, guards) and of turbulence models in isolation.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoPressure;

impl PressureSolver for NoPressure {
    fn name(&self) -> &'static str {
        "no-pressure"
    }

    fn project(&mut self, _ctx: &mut StepContext<'_>) -> Result<SolveReport, SimError> {
        Ok(SolveReport::none())
    }
}
