//! DFSPH, divergence-free SPH (Bender and Koschier 2015, 2017), in the robust form of
//! `docs/methods.md` section 6.
//!
//! Per step, each stage in its own file:
//! - `prepare`: the factors `f_i = 1 / (|sum_j V0 ∇W_ij + sum_b V_b ∇W_ib|^2 + sum_j |V0 ∇W_ij|^2)`
//!   (`factors_and_rates_from_sums` in `dfsph/factors.rs`; Eq. 11 of the 2017 paper) and the
//!   density rate of `u(n)`, the divergence source, per particle from the step's pair sums;
//! - `correct_divergence`: the divergence solve on `u(n)` (`divergence_solve` in
//!   `dfsph/divergence_solve.rs`; Algorithm 2): source the positive part of the density rate,
//!   none for particles with fewer than 20 neighbours, tolerance
//!   `max_divergence_error_percent` % of rho0 per dt;
//! - `project`: the constant-density solve on the predicted velocities (`density_solve` in
//!   `dfsph/density_solve.rs`; Algorithm 3): source `1 - rho_adv`, tolerance
//!   `max_density_error_percent` % of rho0, then `v += dt a(kappa)`.
//!
//! Both stages run one solve (`solve_kappa` in `dfsph/kappa_solve.rs`: warm start, iteration,
//! `v += dt a(kappa)`, the unknown stored), a relaxed Jacobi iteration (`dfsph/jacobi.rs`) on
//! one operator: with rest volumes `V0 = m / rho0` and the unknown `kappa_i = rho0 p_i / rho_i^2`
//! (m^2/s^2, the paper's `kappa / rho` made independent of the time step), the pressure
//! acceleration is `a_i = -sum_j V0 (kappa_i + kappa_j) ∇W_ij - sum_b V_b kappa_i ∇W_ib` (the
//! symmetric SPH pressure force with Akinci's one-sided boundary term), the operator is
//! `(A kappa)_i = sum_j V0 (a_i - a_j) . ∇W_ij + sum_b V_b a_i . ∇W_ib` with diagonal `-1 / f_i`,
//! and a sweep is `kappa_i <- max(kappa_i - omega (s_i - tau (A kappa)_i) f_i / tau, 0)` with
//! `tau = dt^2` (density) or `dt` (divergence). The error of an iterate is
//! `mean_i max(tau (A kappa)_i - s_i, 0)`, the compression left once its acceleration is
//! applied, and the iterate that is applied is the one whose error was measured.
//!
//! The physical pressure (the `pressure` field, Pa) is
//! `p_i = (kappa_i + kappa_v,i dt_v / dt) rho_i^2 / rho0`: the pressure whose impulse over the
//! step's `dt` equals those of the density solve and of the divergence solve (`kappa_v`,
//! applied over the previous step's `dt_v`).

mod density_solve;
mod divergence_solve;
mod factors;
mod jacobi;
mod kappa_solve;

use crate::PRESSURE_FIELD;
use crate::validate;
use serde::{Deserialize, Serialize};
use sph_core::pair_sums::measure_vorticity_and_pair_sums;
use sph_core::{
    FieldId, Fluid, InitContext, PairSums, PressureSolver, Real, SimError, SolveReport, StateReader, StateWriter,
    StepContext, Vec3,
};

/// The fluid field holding the density solve's unknown `kappa = rho0 p / rho^2` (m^2/s^2),
/// the warm start of the next step.
pub const KAPPA_FIELD: &str = "dfsph_kappa";
/// The fluid field holding the divergence solve's unknown `kappa_v` (m^2/s^2 at the `dt` it
/// was solved with), the warm start of the next step.
pub const KAPPA_V_FIELD: &str = "dfsph_kappa_v";

/// DFSPH's parameters (the scene file's `{"type": "dfsph", ...}` block).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DfsphParams {
    /// Density solve: stop when the mean predicted compression is at most this, in percent
    /// of rho0. Default 0.01 %, SPlisHSPlasH's default and the value of `docs/methods.md`,
    /// tight enough that a tank holds its volume to a part in 10^4 per step.
    pub max_density_error_percent: Real,
    /// Density solve: Jacobi sweeps at least. Default 2: one sweep can look converged on a
    /// warm start that a second sweep would still change (`docs/methods.md` section 6).
    pub min_iterations: u32,
    /// Density solve: Jacobi sweeps at most. Default 100; a step that hits it is reported
    /// (`converged = false`), and strict runs stop.
    pub max_iterations: u32,
    /// Whether the divergence solve runs in `correct_divergence`. Default true: it is what
    /// makes DFSPH stable at large steps (Bender and Koschier 2017, Section 3.2).
    pub divergence_solve_enabled: bool,
    /// Divergence solve: stop when the mean compression rate times dt is at most this, in
    /// percent of rho0. Default 0.1 %, SPlisHSPlasH's default: the divergence solve only has
    /// to keep the density solve's work small.
    pub max_divergence_error_percent: Real,
    /// Divergence solve: Jacobi sweeps at least. Default 1.
    pub min_divergence_iterations: u32,
    /// Divergence solve: Jacobi sweeps at most. Default 100.
    pub max_divergence_iterations: u32,
    /// Particles with fewer neighbours than this (fluid and boundary) get no divergence
    /// source. Default 20, Bender and Koschier's value for 3D: near the free surface the
    /// velocity divergence is dominated by particle deficiency, not by compression.
    pub divergence_min_neighbors: u32,
    /// Relaxation omega of the Jacobi sweeps (fraction). Default 0.5 (`docs/methods.md`
    /// section 6): plain Jacobi (1.0) overshoots on the lattice-like arrangements of resting
    /// fluid.
    pub relaxation_fraction: Real,
    /// Warm start: each solve starts from this fraction of the previous step's unknowns.
    /// Default 0.5 (`docs/methods.md` section 6, SPlisHSPlasH): most of the pressure carries
    /// over, but a stale value cannot keep pushing where the fluid has separated.
    pub warm_start_fraction: Real,
}

impl Default for DfsphParams {
    fn default() -> Self {
        Self {
            max_density_error_percent: 0.01,
            min_iterations: 2,
            max_iterations: 100,
            divergence_solve_enabled: true,
            max_divergence_error_percent: 0.1,
            min_divergence_iterations: 1,
            max_divergence_iterations: 100,
            divergence_min_neighbors: 20,
            relaxation_fraction: 0.5,
            warm_start_fraction: 0.5,
        }
    }
}

impl DfsphParams {
    /// Checks every range; errors name the key as `{path}.field`.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        validate::tolerance_percent(path, "max_density_error_percent", self.max_density_error_percent)?;
        validate::iteration_range(
            path,
            "min_iterations",
            self.min_iterations,
            "max_iterations",
            self.max_iterations,
        )?;
        validate::tolerance_percent(path, "max_divergence_error_percent", self.max_divergence_error_percent)?;
        validate::iteration_range(
            path,
            "min_divergence_iterations",
            self.min_divergence_iterations,
            "max_divergence_iterations",
            self.max_divergence_iterations,
        )?;
        validate::fraction(path, "relaxation_fraction", self.relaxation_fraction, false)?;
        validate::fraction(path, "warm_start_fraction", self.warm_start_fraction, true)?;
        Ok(())
    }
}

/// The fields DFSPH registers on the fluid.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DfsphFields {
    pub kappa: FieldId,
    pub kappa_v: FieldId,
    pub pressure: FieldId,
}

impl DfsphFields {
    fn register(fluid: &mut Fluid) -> Result<Self, SimError> {
        Ok(Self {
            kappa: fluid.register_scalar_field(KAPPA_FIELD)?,
            kappa_v: fluid.register_scalar_field(KAPPA_V_FIELD)?,
            pressure: fluid.register_scalar_field(PRESSURE_FIELD)?,
        })
    }
}

/// Per-step buffers, resized (not reallocated) to the particle count.
#[derive(Clone, Debug, Default)]
pub(crate) struct DfsphScratch {
    /// The factors `f_i` of this step (m^2).
    pub factors: Vec<Real>,
    /// `sum_j V0 grad W_ij + sum_b V_b grad W_ib` of this step (1/m), constant through both
    /// solves.
    pub gradient_sums: Vec<Vec3>,
    /// The density rate of `u(n)` (1/s), measured in the pass of the factors: the divergence
    /// source.
    pub rates: Vec<Real>,
    /// Pair sums (and the curl measured with them) taken by `prepare` itself when the
    /// context brings none.
    pub own_sums: PairSums,
    /// See `own_sums`.
    pub own_vorticity: Vec<Vec3>,
    /// The right-hand side of the running solve.
    pub source: Vec<Real>,
    /// The unknowns of the running solve.
    pub kappa: Vec<Real>,
    /// The pressure accelerations of the running solve (m/s^2).
    pub accel: Vec<Vec3>,
    /// `(A kappa)` of the running solve.
    pub a_kappa: Vec<Real>,
}

impl DfsphScratch {
    fn resize_solve_buffers(&mut self, n: usize) {
        self.source.resize(n, 0.0);
        self.kappa.resize(n, 0.0);
        self.accel.resize(n, Vec3::zeros());
        self.a_kappa.resize(n, 0.0);
    }
}

/// The DFSPH pressure solver. `DfsphSolver::default()` runs with [`DfsphParams::default`].
#[derive(Clone, Debug, Default)]
pub struct DfsphSolver {
    params: DfsphParams,
    fields: Option<DfsphFields>,
    scratch: DfsphScratch,
    /// The `dt` of the last divergence solve (s); 0 before the first.
    divergence_dt_s: Real,
    /// Whether the divergence solve ran in the current step.
    divergence_ran: bool,
    /// Whether `scratch.rates` is the density rate of the current velocities: set by
    /// `prepare`, spent by the divergence solve (which otherwise runs `prepare` itself).
    rates_fresh: bool,
    /// The neighbour lists' generation that `scratch.factors` and `scratch.gradient_sums`
    /// were measured on (`None` before the first `prepare`; their length is the count).
    prepared_for: Option<u64>,
}

impl DfsphSolver {
    /// A solver with validated parameters.
    pub fn new(params: DfsphParams) -> Result<Self, SimError> {
        params.validate("pressure")?;
        Ok(Self {
            params,
            ..Self::default()
        })
    }

    /// Whether the factors and gradient sums belong to the context's lists: measured on the
    /// same build of them (`Neighborhood::generation`) for the same particle count. A caller
    /// that rebuilds the lists and calls a solve without `prepare` then gets them re-measured
    /// rather than an operator of the old lists.
    fn prepared_for_lists(&self, ctx: &StepContext<'_>) -> bool {
        self.prepared_for == Some(ctx.neighbors.generation()) && self.scratch.factors.len() == ctx.fluid.len()
    }

    /// The parameters.
    pub fn params(&self) -> &DfsphParams {
        &self.params
    }

    /// The factors `f_i` of the current step (m^2), as computed in `prepare`.
    pub fn factors(&self) -> &[Real] {
        &self.scratch.factors
    }

    fn fields(&mut self, fluid: &mut Fluid) -> Result<DfsphFields, SimError> {
        match self.fields {
            Some(fields) => Ok(fields),
            None => Ok(*self.fields.insert(DfsphFields::register(fluid)?)),
        }
    }
}

impl PressureSolver for DfsphSolver {
    fn name(&self) -> &'static str {
        "dfsph"
    }

    fn init(&mut self, ctx: &mut InitContext<'_>) -> Result<(), SimError> {
        self.fields = Some(DfsphFields::register(ctx.fluid)?);
        Ok(())
    }

    /// The DFSPH factors on the current positions and the density rate of the current
    /// velocities, the divergence source (`dfsph/factors.rs`): per particle from the
    /// context's [`sph_core::PairSums`] when the simulation measured them, else from sums it
    /// measures itself (one pass over the pairs).
    fn prepare(&mut self, ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        self.fields(ctx.fluid)?;
        self.divergence_ran = false;
        let n = ctx.fluid.len();
        self.scratch.factors.resize(n, 0.0);
        self.scratch.gradient_sums.resize(n, Vec3::zeros());
        self.scratch.rates.resize(n, 0.0);
        let DfsphScratch {
            factors,
            gradient_sums,
            rates,
            own_sums,
            own_vorticity,
            ..
        } = &mut self.scratch;
        let sums = match ctx.pair_sums.filter(|s| s.len() == n) {
            Some(sums) => sums,
            None => {
                measure_vorticity_and_pair_sums(ctx.fluid, ctx.boundary, ctx.neighbors, own_vorticity, own_sums);
                &*own_sums
            }
        };
        factors::factors_and_rates_from_sums(sums, ctx.fluid.rest_volume(), factors, gradient_sums, rates);
        self.rates_fresh = true;
        self.prepared_for = Some(ctx.neighbors.generation());
        Ok(())
    }

    /// The divergence solve on `u(n)` with the previous step's `dt`
    /// (`dfsph/divergence_solve.rs`).
    fn correct_divergence(&mut self, ctx: &mut StepContext<'_>) -> Result<SolveReport, SimError> {
        if !self.params.divergence_solve_enabled {
            return Ok(SolveReport::none());
        }
        let fields = self.fields(ctx.fluid)?;
        if !self.rates_fresh || !self.prepared_for_lists(ctx) {
            self.prepare(ctx)?;
        }
        let report =
            divergence_solve::divergence_solve(ctx, &self.params, fields, &mut self.scratch, self.divergence_dt_s);
        self.rates_fresh = false;
        self.divergence_dt_s = ctx.dt;
        self.divergence_ran = true;
        Ok(report)
    }

    /// The constant-density solve on the predicted velocities (`dfsph/density_solve.rs`).
    fn project(&mut self, ctx: &mut StepContext<'_>) -> Result<SolveReport, SimError> {
        let fields = self.fields(ctx.fluid)?;
        if !self.prepared_for_lists(ctx) {
            // Lists other than the divergence solve's: its kappa belongs to those, so
            // `prepare` clears `divergence_ran` and the stored pressure leaves it out.
            self.prepare(ctx)?;
        }
        let divergence_dt = if self.divergence_ran { self.divergence_dt_s } else { 0.0 };
        let report = density_solve::density_solve(ctx, &self.params, fields, &mut self.scratch, divergence_dt);
        self.divergence_ran = false;
        Ok(report)
    }

    /// The time step of the last divergence solve, which scales the next one's warm start
    /// (the warm starts themselves are the `kappa` fields, which the fluid carries).
    fn save_state(&self, out: &mut StateWriter) -> Result<(), SimError> {
        out.real(self.divergence_dt_s);
        Ok(())
    }

    fn restore_state(&mut self, state: &mut StateReader<'_>) -> Result<(), SimError> {
        self.divergence_dt_s = state.real()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests;
