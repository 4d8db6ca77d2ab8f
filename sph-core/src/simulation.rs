//! The simulation: state, plugins and the step (`docs/architecture.md`, "The step").

use crate::boundary::Boundary;
use crate::context::{InitContext, StepContext};
use crate::diagnostics::{StepMetrics, is_interior, state_measures};
use crate::emitter::{Emitter, EmitterState};
use crate::error::SimError;
use crate::fluid::Fluid;
use crate::forces::set_non_pressure_accelerations;
use crate::grid::morton_code;
use crate::kernel::CubicSpline;
use crate::neighbors::Neighborhood;
use crate::operators::compute_densities;
use crate::pair_sums::{PairSums, measure_vorticity_and_pair_sums};
use crate::pressure::{PressureSolver, SolveReport};
use crate::real::{Aabb, Real, Vec3};
use crate::reduce::max_f64;
use crate::state_codec::{StateReader, StateWriter};
use crate::time_step::TimeStepConfig;
use crate::turbulence::{CorrectionStage, TurbulenceModel};
use rayon::prelude::*;
use std::time::Instant;

/// The time step grows by at most this factor from one step to the next. From rest the CFL
/// condition allows the largest step at once (no velocity yet), and a column released from
/// rest then falls a whole `dt_max` before any pressure acts: IISPH then met 10 % compression
/// and released it as a 2.7 % rise of the energy on the dam break. Growing by 1.5 reaches
/// 5 ms from 1 ms in four steps.
pub const MAX_TIME_STEP_GROWTH: Real = 1.5;

/// How far beyond the initial scene (fluid, boundary and domain) a fluid particle may travel,
/// in support radii, before the run stops with [`SimError::Escaped`]. At `1e5 h` from the
/// scene an f32 coordinate resolves about `0.01 h`, the coarsest at which the kernel is
/// still meaningful; and a particle that far away has diverged in any scene of this project.
pub const ESCAPE_DISTANCE_SUPPORT_RADII: Real = 1.0e5;

/// The physical and numerical settings of a simulation (everything but the particles and
/// the plugins).
#[derive(Clone, Debug, PartialEq)]
pub struct SimulationConfig {
    /// Gravity (m/s^2); default (0, -9.81, 0).
    pub gravity_m_s2: Vec3,
    /// Kinematic viscosity of Eq. (8) between fluid particles (m^2/s); default 0.01.
    pub viscosity_m2_s: Real,
    /// Viscosity against boundaries (m^2/s); default 0 (free slip but for pressure).
    pub boundary_viscosity_m2_s: Real,
    /// The adaptive time step.
    pub time_step: TimeStepConfig,
    /// Particles leaving this box are removed and counted; `None` keeps every particle.
    pub domain: Option<Aabb>,
    /// Outflow boxes (open channel ends inside the domain): fluid particles inside or on any
    /// of them are removed at the end of every step, with the domain's leavers, and counted
    /// in [`Simulation::removed_particles`]; particles that start in one are dropped by
    /// [`Simulation::new`] like those outside the domain. Each box needs `min < max` on every
    /// axis. Default: none.
    pub outflow: Vec<Aabb>,
    /// Inflow faces emitting new fluid particles ([`Emitter`]), in this order, at the end of
    /// every step after the removals and before the neighbour rebuild; counted in
    /// [`Simulation::emitted_particles`]. Default: none.
    pub emitters: Vec<Emitter>,
    /// The height of the floor along `-g` (m), the zero of the potential energy.
    pub floor_height_m: Real,
    /// Reorder the fluid by z-order of its grid cell every this many steps (0: never). Default
    /// 4: on `dam-break-cube` the neighbour build took 37 ms per step when reordering every 16
    /// steps, 29 ms every 4, and 27 ms every step plus 1.7 ms for the reorder itself.
    pub reorder_interval_steps: u32,
    /// Turn a solver stopping at its iteration limit into [`SimError::SolverLimit`].
    pub strict_solver_limits: bool,
    /// The seed handed to plugins without a seed of their own.
    pub seed: u64,
    /// A fluid particle faster than this many times the scene's reference speed, plus the
    /// fastest boundary particle of the step, stops the run with [`SimError::TooFast`]. The
    /// reference speed is the largest of `sqrt(2 |g| H)` (H: the initial scene's extent along
    /// gravity), the fastest initial fluid particle and the fastest emitter; a scene where
    /// all three are zero has no bound. Default 100; 0 switches the check off.
    pub speed_bound_factor: Real,
    /// The fastest a boundary particle moves during the run (m/s), counted in the scene's
    /// reference speed ([`Simulation::reference_speed_m_s`]) with the boundary's speed at
    /// t = 0. The scene builder takes it from the bodies' prescribed motions; default 0 (the
    /// boundary's initial velocities only).
    pub body_speed_m_s: Real,
}

impl Default for SimulationConfig {
    fn default() -> Self {
        Self {
            gravity_m_s2: Vec3::new(0.0, -9.81, 0.0),
            viscosity_m2_s: 0.01,
            boundary_viscosity_m2_s: 0.0,
            time_step: TimeStepConfig::default(),
            domain: None,
            outflow: Vec::new(),
            emitters: Vec::new(),
            floor_height_m: 0.0,
            reorder_interval_steps: 4,
            strict_solver_limits: false,
            seed: 0,
            speed_bound_factor: 100.0,
            body_speed_m_s: 0.0,
        }
    }
}

/// Wall time of each phase of the last step (ms), for profiles (`cargo xtask bench`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTimings {
    /// `PressureSolver::prepare` (DFSPH factors).
    pub prepare_ms: f64,
    /// The divergence solve.
    pub divergence_ms: f64,
    /// Gravity and viscosity.
    pub forces_ms: f64,
    /// The turbulence model: its accelerations, `observe` and its correction.
    pub turbulence_ms: f64,
    /// The projection (density solve).
    pub projection_ms: f64,
    /// Advection, body motion, removal, emission, checks and reordering.
    pub advance_ms: f64,
    /// Neighbour lists with cached kernel gradients, and densities.
    pub neighbors_ms: f64,
    /// Vorticity and diagnostics.
    pub diagnostics_ms: f64,
}

/// Reusable buffers of the step, so that it allocates nothing after the first step.
#[derive(Debug, Default)]
struct StepScratch {
    keep: Vec<bool>,
    sort_keys: Vec<u64>,
    permutation: Vec<u32>,
}

/// A running simulation: the fluid, the boundaries, the neighbour structure, one pressure
/// solver and one turbulence model.
#[derive(Debug)]
pub struct Simulation {
    /// The fluid particles.
    pub fluid: Fluid,
    /// The boundary particles.
    pub boundary: Boundary,
    /// Pair lists, current for the positions between steps.
    pub neighbors: Neighborhood,
    pair_sums: PairSums,
    kernel: CubicSpline,
    config: SimulationConfig,
    pressure: Box<dyn PressureSolver>,
    turbulence: Box<dyn TurbulenceModel>,
    time_s: f64,
    step: u64,
    dt_prev: Real,
    removed: usize,
    emitted: usize,
    emitter_states: Vec<EmitterState>,
    /// The box a fluid particle must stay in (the initial scene grown by
    /// [`ESCAPE_DISTANCE_SUPPORT_RADII`] support radii).
    resolvable: Aabb,
    /// [`SimulationConfig::speed_bound_factor`] times the scene's reference speed (m/s);
    /// infinite when there is no bound.
    speed_bound_m_s: Real,
    /// The scene's speed scale (m/s): see [`Simulation::reference_speed_m_s`].
    reference_speed_m_s: Real,
    last_divergence: SolveReport,
    last_density: SolveReport,
    timings: StepTimings,
    scratch: StepScratch,
}

impl Simulation {
    /// Builds a simulation: validates the configuration, sorts the fluid, builds the
    /// neighbour lists and densities, and initialises both plugins.
    pub fn new(
        mut fluid: Fluid,
        boundary: Boundary,
        config: SimulationConfig,
        pressure: Box<dyn PressureSolver>,
        turbulence: Box<dyn TurbulenceModel>,
    ) -> Result<Self, SimError> {
        let r = fluid.particle_radius();
        if !(r > 0.0 && r.is_finite()) {
            return Err(SimError::invalid("particle_radius_m", r, "a positive number of metres"));
        }
        if !(fluid.rest_density() > 0.0 && fluid.rest_density().is_finite()) {
            return Err(SimError::invalid(
                "rest_density_kg_m3",
                fluid.rest_density(),
                "a positive density",
            ));
        }
        config.time_step.validate("time_step")?;
        for (field, nu) in [
            ("viscosity_m2_s", config.viscosity_m2_s),
            ("boundary_viscosity_m2_s", config.boundary_viscosity_m2_s),
        ] {
            if !(nu >= 0.0 && nu.is_finite()) {
                return Err(SimError::invalid(
                    field,
                    nu,
                    "a finite, non-negative kinematic viscosity in m^2/s",
                ));
            }
        }
        let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
        for (field, values) in [
            ("fluid.positions", &fluid.positions),
            ("fluid.velocities", &fluid.velocities),
            ("boundary.positions", &boundary.positions),
        ] {
            if let Some(i) = values.iter().position(|v| !finite(v)) {
                return Err(SimError::invalid(
                    format!("{field}[{i}]"),
                    format!("{:?}", values[i].as_slice()),
                    "three finite numbers (m or m/s)",
                ));
            }
        }
        if !(config.speed_bound_factor >= 0.0 && config.speed_bound_factor.is_finite()) {
            return Err(SimError::invalid(
                "speed_bound_factor",
                config.speed_bound_factor,
                "a finite, non-negative factor (0 switches the speed check off)",
            ));
        }
        if !config.gravity_m_s2.iter().all(|g| g.is_finite()) {
            return Err(SimError::invalid(
                "gravity_m_s2",
                format!("{:?}", config.gravity_m_s2),
                "three finite numbers",
            ));
        }
        for (i, b) in config.outflow.iter().enumerate() {
            let ordered = (0..3).all(|k| b.min[k].is_finite() && b.max[k].is_finite() && b.min[k] < b.max[k]);
            if !ordered {
                return Err(SimError::invalid(
                    format!("outflow[{i}]"),
                    format!("min {:?}, max {:?}", b.min.as_slice(), b.max.as_slice()),
                    "a box of finite corners with min < max on every axis (m)",
                ));
            }
        }
        for (i, e) in config.emitters.iter().enumerate() {
            e.validate(&format!("emitters[{i}]"))?;
        }
        let kernel = CubicSpline::for_particle_radius(r);
        let resolvable = resolvable_extent(
            &fluid,
            &boundary,
            config.domain,
            &config.emitters,
            kernel.support_radius(),
        );
        // Drop particles that start outside the domain or in an outflow box before anything
        // sees them.
        if config.domain.is_some() || !config.outflow.is_empty() {
            let keep: Vec<bool> = fluid
                .positions
                .iter()
                .map(|p| stays(config.domain.as_ref(), &config.outflow, p))
                .collect();
            fluid.retain(&keep);
        }
        fluid.reserve_ids_after_existing();
        let emitter_states = config.emitters.iter().map(|_| EmitterState::new()).collect();
        let reference = reference_speed(&fluid, &boundary, &config.emitters, config.gravity_m_s2);
        let reference_speed_m_s = reference.max(config.body_speed_m_s).max(boundary.max_speed());
        let speed_bound_m_s = if config.speed_bound_factor > 0.0 && reference > 0.0 {
            config.speed_bound_factor * reference
        } else {
            Real::INFINITY
        };
        let mut sim = Self {
            fluid,
            boundary,
            neighbors: Neighborhood::new(),
            pair_sums: PairSums::default(),
            kernel,
            dt_prev: config.time_step.initial_s,
            config,
            pressure,
            turbulence,
            time_s: 0.0,
            step: 0,
            removed: 0,
            emitted: 0,
            emitter_states,
            resolvable,
            speed_bound_m_s,
            reference_speed_m_s,
            last_divergence: SolveReport::none(),
            last_density: SolveReport::none(),
            timings: StepTimings::default(),
            scratch: StepScratch::default(),
        };
        sim.boundary.update(0.0);
        sim.reorder();
        sim.refresh_neighbors_and_densities();
        let mut ictx = InitContext {
            fluid: &mut sim.fluid,
            boundary: &sim.boundary,
            neighbors: &sim.neighbors,
            kernel: &sim.kernel,
            seed: sim.config.seed,
            reference_speed_m_s: sim.reference_speed_m_s,
        };
        sim.pressure.init(&mut ictx)?;
        sim.turbulence.init(&mut ictx)?;
        sim.update_vorticity();
        Ok(sim)
    }

    /// Recomputes what the next step starts from (pair lists, densities, volumes, the
    /// vorticity and the [`PairSums`]) after code outside the step changed particle positions,
    /// velocities or the boundary. [`Simulation::step`] keeps them current on its own.
    pub fn refresh(&mut self) {
        self.neighbors.invalidate_boundary();
        self.refresh_neighbors_and_densities();
        self.update_vorticity();
    }

    /// The version of [`Simulation::save_state`]'s layout; a checkpoint of another version
    /// is refused.
    pub const STATE_VERSION: u32 = 1;

    /// Writes the state between two steps: time, step, the last time step, the removal and
    /// emission counters and each emitter's progress, every fluid array and registered field,
    /// and the pressure solver's and turbulence model's own state (each tagged with its
    /// name). The boundary, the neighbour lists, the densities and the vorticity are not
    /// written: [`Simulation::restore_state`] recomputes them from the positions and the
    /// time exactly as the end of a step does.
    pub fn save_state(&self, out: &mut StateWriter) -> Result<(), SimError> {
        out.u32(Self::STATE_VERSION);
        out.f64(self.time_s);
        out.u64(self.step);
        out.real(self.dt_prev);
        out.usize(self.removed);
        out.usize(self.emitted);
        out.usize(self.emitter_states.len());
        for e in &self.emitter_states {
            out.u64(e.layers());
        }
        self.fluid.save_state(out);
        let mut section = StateWriter::new();
        self.pressure.save_state(&mut section)?;
        out.str(self.pressure.name());
        out.bytes(&section.into_bytes());
        let mut section = StateWriter::new();
        self.turbulence.save_state(&mut section)?;
        out.str(self.turbulence.name());
        out.bytes(&section.into_bytes());
        Ok(())
    }

    /// Reads what [`Simulation::save_state`] wrote into this simulation, which must have been
    /// built from the same scene (same solver, model, emitters and registered fields), then
    /// moves the bodies to the saved time and rebuilds the neighbour lists, densities and
    /// vorticity, so that the next step is the one the saved run would have taken. An error
    /// leaves this simulation unusable (build a new one).
    pub fn restore_state(&mut self, state: &mut StateReader<'_>) -> Result<(), SimError> {
        let mismatch = |reason: String| SimError::Checkpoint {
            section: "simulation",
            reason,
        };
        let version = state.u32()?;
        if version != Self::STATE_VERSION {
            return Err(mismatch(format!(
                "state version {version}, this build reads version {}",
                Self::STATE_VERSION
            )));
        }
        let time_s = state.f64()?;
        let step = state.u64()?;
        let dt_prev = state.real()?;
        let removed = state.usize()?;
        let emitted = state.usize()?;
        let emitters = state.usize()?;
        if emitters != self.emitter_states.len() {
            return Err(mismatch(format!(
                "{emitters} emitters, this scene has {}",
                self.emitter_states.len()
            )));
        }
        let mut layers = Vec::with_capacity(emitters);
        for _ in 0..emitters {
            layers.push(state.u64()?);
        }
        if !(time_s.is_finite() && time_s >= 0.0 && dt_prev.is_finite() && dt_prev > 0.0) {
            return Err(mismatch(format!("time {time_s} s and last time step {dt_prev} s")));
        }
        self.fluid.restore_state(state)?;
        let mut plugin_section = |expected: &'static str| -> Result<StateReader<'_>, SimError> {
            let name = state.string()?;
            if name != expected {
                return Err(mismatch(format!("state of `{name}` where this run has `{expected}`")));
            }
            Ok(StateReader::new(state.bytes()?, expected))
        };
        let mut section = plugin_section(self.pressure.name())?;
        self.pressure.restore_state(&mut section)?;
        section.finish()?;
        let mut section = plugin_section(self.turbulence.name())?;
        self.turbulence.restore_state(&mut section)?;
        section.finish()?;
        state.finish()?;
        self.time_s = time_s;
        self.step = step;
        self.dt_prev = dt_prev;
        self.removed = removed;
        self.emitted = emitted;
        self.emitter_states = layers.into_iter().map(EmitterState::with_layers).collect();
        self.boundary.update(self.time_s as Real);
        self.refresh();
        Ok(())
    }

    /// The per-particle pair sums the next step starts from.
    pub fn pair_sums(&self) -> &PairSums {
        &self.pair_sums
    }

    /// The kernel.
    pub fn kernel(&self) -> &CubicSpline {
        &self.kernel
    }

    /// The scene's speed scale (m/s), handed to the methods at `init` (WCSPH sets its sound
    /// speed from it): the largest of `sqrt(2 |g| H)` (H: the initial fluid's and
    /// boundary's extent along gravity), the fastest initial fluid particle, the fastest
    /// emitter and the fastest boundary particle ([`SimulationConfig::body_speed_m_s`] and
    /// the boundary's velocities at t = 0).
    pub fn reference_speed_m_s(&self) -> Real {
        self.reference_speed_m_s
    }

    /// The configuration.
    pub fn config(&self) -> &SimulationConfig {
        &self.config
    }

    /// Whether a solver stopping at its iteration limit without reaching its tolerance stops
    /// the run with [`SimError::SolverLimit`] (`sph run --strict`) rather than being reported
    /// in the metrics only ([`SimulationConfig::strict_solver_limits`]).
    pub fn set_strict_solver_limits(&mut self, strict: bool) {
        self.config.strict_solver_limits = strict;
    }

    /// The pressure solver.
    pub fn pressure_solver(&self) -> &dyn PressureSolver {
        self.pressure.as_ref()
    }

    /// The turbulence model.
    pub fn turbulence_model(&self) -> &dyn TurbulenceModel {
        self.turbulence.as_ref()
    }

    /// The simulated time (s).
    pub fn time(&self) -> f64 {
        self.time_s
    }

    /// Completed steps.
    pub fn steps_done(&self) -> u64 {
        self.step
    }

    /// Fluid particles removed so far because they left the domain or entered an outflow
    /// box ([`SimulationConfig::outflow`]).
    pub fn removed_particles(&self) -> usize {
        self.removed
    }

    /// Fluid particles added so far by the emitters ([`SimulationConfig::emitters`]).
    pub fn emitted_particles(&self) -> usize {
        self.emitted
    }

    /// The last step's divergence and density solve reports.
    pub fn last_solve_reports(&self) -> (SolveReport, SolveReport) {
        (self.last_divergence, self.last_density)
    }

    /// Wall time of each phase of the last step.
    pub fn last_timings(&self) -> StepTimings {
        self.timings
    }

    /// The diagnostics of the current state (the metrics of step 0 before any step).
    ///
    /// `vorticity_interior_mean` averages over the particles that
    /// [`crate::diagnostics::is_interior`] accepts, read from the pair lists in the same
    /// reduction as the other means (no pass of its own, nothing allocated); it is 0 when the
    /// pair lists are not current for the fluid's particle count (call [`Simulation::refresh`]
    /// after adding or removing particles outside the step).
    pub fn measure(&self, step_ms: f64, dt: f64) -> StepMetrics {
        let n = self.fluid.len();
        let nb = &self.neighbors;
        let lists_current =
            nb.fluid.num_particles() == n && nb.boundary.num_particles() == n && nb.fluid.kernel_sums.len() == n;
        let (w_zero, rest_volume) = (self.kernel.w_zero(), self.fluid.rest_volume());
        let m = state_measures(
            &self.fluid.velocities,
            &self.fluid.positions,
            &self.fluid.vorticity,
            &self.fluid.densities,
            self.fluid.rest_density(),
            self.config.gravity_m_s2,
            self.config.floor_height_m,
            |i| lists_current && is_interior(nb, i, w_zero, rest_volume),
        );
        let total = m.kinetic + m.potential;
        StepMetrics {
            step: self.step,
            time: self.time_s,
            dt,
            fluid_particles: n,
            kinetic_energy: m.kinetic,
            potential_energy: m.potential,
            total_energy: total,
            kinetic_fraction: if total != 0.0 { m.kinetic / total } else { 0.0 },
            vorticity_mean: m.vorticity,
            density_error_avg_percent: m.compression_avg_percent,
            density_error_max_percent: m.compression_max_percent,
            pressure_iterations: self.last_density.iterations,
            divergence_iterations: self.last_divergence.iterations,
            step_ms,
            vorticity_interior_mean: m.vorticity_interior,
            enstrophy: m.enstrophy,
        }
    }

    fn context(&mut self, dt: Real) -> StepContext<'_> {
        StepContext {
            fluid: &mut self.fluid,
            boundary: &self.boundary,
            neighbors: &self.neighbors,
            kernel: &self.kernel,
            pair_sums: Some(&self.pair_sums),
            dt,
            time_s: self.time_s as Real,
            step: self.step,
            gravity_m_s2: self.config.gravity_m_s2,
            viscosity_m2_s: self.config.viscosity_m2_s,
        }
    }

    /// Advances one step, in the order of `docs/architecture.md` ("The step"), and returns its
    /// metrics.
    pub fn step(&mut self) -> Result<StepMetrics, SimError> {
        let started = Instant::now();
        if self.fluid.is_empty() {
            return Err(SimError::invalid(
                "fluid_blocks",
                "no particles",
                "at least one fluid particle inside the domain",
            ));
        }
        let strict = self.config.strict_solver_limits;
        let step = self.step;
        let dt_prev = self.dt_prev;
        let (gravity, nu, nu_b, h) = (
            self.config.gravity_m_s2,
            self.config.viscosity_m2_s,
            self.config.boundary_viscosity_m2_s,
            self.kernel.support_radius(),
        );
        let time_step = self.config.time_step;
        let spacing = self.fluid.particle_spacing();
        let boundary_speed = self.boundary.max_speed();

        // 1-3: densities are current; solver preparation; divergence solve on u(n).
        let mut pressure = std::mem::replace(&mut self.pressure, Box::new(Placeholder));
        let mut turbulence = std::mem::replace(&mut self.turbulence, Box::new(crate::turbulence::NoTurbulence));
        let mut timings = StepTimings::default();
        let mut clock = Instant::now();
        let mut lap = |slot: &mut f64| {
            let now = Instant::now();
            *slot += (now - clock).as_secs_f64() * 1e3;
            clock = now;
        };
        let result = (|| {
            let mut ctx = self.context(dt_prev);
            pressure.prepare(&mut ctx)?;
            lap(&mut timings.prepare_ms);
            let divergence = pressure.correct_divergence(&mut ctx)?;
            check_limit(strict, pressure.name(), "divergence", &divergence, step)?;
            lap(&mut timings.divergence_ms);

            // 4: non-pressure accelerations.
            set_non_pressure_accelerations(ctx.fluid, ctx.boundary, ctx.neighbors, h, gravity, nu, nu_b);
            lap(&mut timings.forces_ms);
            turbulence.add_accelerations(&mut ctx)?;
            lap(&mut timings.turbulence_ms);

            // 5: the time step from the predicted speeds and the solver's own limit.
            let (v, a) = (&ctx.fluid.velocities, &ctx.fluid.accelerations);
            let u_max = max_f64(v.len(), |i| (v[i] + a[i] * dt_prev).norm() as f64) as Real;
            let first = if step == 0 { Some(time_step.initial_s) } else { None };
            let limit = [
                pressure.max_time_step_s(&ctx),
                first,
                TimeStepConfig::viscous_limit(spacing, nu.max(nu_b)),
                (step > 0).then_some(dt_prev * MAX_TIME_STEP_GROWTH),
            ]
            .into_iter()
            .flatten()
            .reduce(Real::min);
            let dt = time_step.choose(spacing, u_max.max(boundary_speed), limit);
            ctx.dt = dt;

            lap(&mut timings.forces_ms);

            // 6: the model sees u(n), a and dt.
            turbulence.observe(&ctx)?;
            lap(&mut timings.turbulence_ms);

            // 7-8: prediction, projection, correction.
            ctx.fluid
                .velocities
                .par_iter_mut()
                .zip(ctx.fluid.accelerations.par_iter())
                .for_each(|(v, a)| *v += a * dt);
            let stage = turbulence.correction_stage();
            lap(&mut timings.forces_ms);
            if stage == CorrectionStage::BeforeProjection {
                turbulence.correct_velocities(&mut ctx)?;
                lap(&mut timings.turbulence_ms);
            }
            let density = pressure.project(&mut ctx)?;
            check_limit(strict, pressure.name(), "density", &density, step)?;
            lap(&mut timings.projection_ms);
            if stage == CorrectionStage::AfterProjection {
                turbulence.correct_velocities(&mut ctx)?;
                lap(&mut timings.turbulence_ms);
            }
            Ok::<_, SimError>((dt, divergence, density))
        })();
        let advance_start = Instant::now();
        self.pressure = pressure;
        self.turbulence = turbulence;
        let (dt, divergence, density) = result?;
        self.last_divergence = divergence;
        self.last_density = density;

        // 9: advance, move bodies, check, remove leavers, emit, reorder, rebuild.
        self.fluid
            .positions
            .par_iter_mut()
            .zip(self.fluid.velocities.par_iter())
            .for_each(|(x, v)| *x += v * dt);
        self.time_s += dt as f64;
        self.step += 1;
        self.dt_prev = dt;
        if self.boundary.has_moving_bodies() {
            self.boundary.update(self.time_s as Real);
            self.neighbors.invalidate_boundary();
        }
        // Checked before the leavers are removed: a non-finite position fails the domain test
        // too, and a diverging particle must stop the run, not vanish from it.
        self.check_state(boundary_speed)?;
        self.remove_leavers();
        // Emitted after the removals (a new layer is never removed the step it appears) and
        // before the rebuild, so that it enters this step's neighbour lists and densities.
        self.emit();
        let interval = self.config.reorder_interval_steps as u64;
        if interval > 0 && self.step.is_multiple_of(interval) {
            self.reorder();
        }
        let mut clock = advance_start;
        let mut lap = |slot: &mut f64| {
            let now = Instant::now();
            *slot += (now - clock).as_secs_f64() * 1e3;
            clock = now;
        };
        lap(&mut timings.advance_ms);
        self.refresh_neighbors_and_densities();
        lap(&mut timings.neighbors_ms);
        self.update_vorticity();
        // The metrics' own pass over the pair lists (the interior test) is part of the step.
        let mut metrics = self.measure(0.0, dt as f64);
        lap(&mut timings.diagnostics_ms);
        self.timings = timings;
        metrics.step_ms = started.elapsed().as_secs_f64() * 1e3;
        Ok(metrics)
    }

    fn refresh_neighbors_and_densities(&mut self) {
        self.neighbors
            .update(&self.fluid.positions, &self.boundary.positions, &self.kernel);
        compute_densities(&mut self.fluid, &self.boundary, &self.neighbors, self.kernel.w_zero());
    }

    /// The vorticity diagnostic, and in the same pass the [`PairSums`] the next step starts
    /// from.
    fn update_vorticity(&mut self) {
        let mut vorticity = std::mem::take(&mut self.fluid.vorticity);
        measure_vorticity_and_pair_sums(
            &self.fluid,
            &self.boundary,
            &self.neighbors,
            &mut vorticity,
            &mut self.pair_sums,
        );
        self.fluid.vorticity = vorticity;
    }

    fn remove_leavers(&mut self) {
        let (domain, outflow) = (self.config.domain.as_ref(), self.config.outflow.as_slice());
        if domain.is_none() && outflow.is_empty() {
            return;
        }
        let keep = &mut self.scratch.keep;
        keep.resize(self.fluid.len(), true);
        keep.par_iter_mut()
            .zip(self.fluid.positions.par_iter())
            .for_each(|(k, p)| *k = stays(domain, outflow, p));
        let leaving = keep.iter().filter(|k| !**k).count();
        if leaving > 0 {
            self.fluid.retain(keep);
            self.removed += leaving;
        }
    }

    /// Every emitter adds the layers due by the current time, in the configuration's order
    /// (sequential, so ids and order do not depend on the thread count).
    fn emit(&mut self) {
        for (emitter, state) in self.config.emitters.iter().zip(&mut self.emitter_states) {
            self.emitted += state.emit(emitter, &mut self.fluid, self.time_s);
        }
    }

    /// A non-finite velocity or position, a particle faster than the scene's speed bound, or
    /// a particle beyond the resolvable extent stops the run with an error naming the
    /// particle, where it is, the step and the first quantity that went bad (the velocity is
    /// updated before the position, so a non-finite velocity is named before the position it
    /// spoils). `boundary_speed` is the fastest boundary particle's speed of the step, the
    /// one its time step was chosen with (measured once per step).
    fn check_state(&self, boundary_speed: Real) -> Result<(), SimError> {
        let (f, resolvable) = (&self.fluid, self.resolvable);
        let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
        let bound = self.speed_bound_m_s + boundary_speed;
        let bound2 = bound * bound;
        let bad = (0..f.len()).into_par_iter().find_first(|&i| {
            !(finite(&f.positions[i])
                && finite(&f.velocities[i])
                && f.velocities[i].norm_squared() <= bound2
                && resolvable.contains(&f.positions[i]))
        });
        let Some(i) = bad else {
            return Ok(());
        };
        let (step, time_s) = (self.step, self.time_s as Real);
        let (particle, id, position_m) = (i, f.ids[i], f.positions[i].into());
        if !finite(&f.velocities[i]) || !finite(&f.positions[i]) {
            let quantity = if finite(&f.velocities[i]) {
                "position"
            } else {
                "velocity"
            };
            return Err(SimError::NonFinite {
                quantity,
                particle,
                id,
                position_m,
                step,
                time_s,
            });
        }
        if f.velocities[i].norm_squared() > bound2 {
            return Err(SimError::TooFast {
                particle,
                id,
                position_m,
                speed_m_s: f.velocities[i].norm(),
                bound_m_s: bound,
                step,
                time_s,
            });
        }
        Err(SimError::Escaped {
            particle,
            id,
            position_m,
            margin_m: ESCAPE_DISTANCE_SUPPORT_RADII * self.kernel.support_radius(),
            step,
            time_s,
        })
    }

    /// Sorts the fluid by the z-order (Morton) code of its grid cell (cells one support
    /// radius wide); every per-particle array and registered field follows.
    fn reorder(&mut self) {
        let n = self.fluid.len();
        let Some(bounds) = Aabb::from_points(&self.fluid.positions) else {
            return;
        };
        // Cells on the neighbour grid's lattice (anchored to the boundary grid), so that a run
        // of particles sorted into one cell stays in one cell of the next neighbour build.
        let h = self.kernel.support_radius();
        let grid = self.neighbors.fluid_grid();
        let origin = if grid.cell_size() == h {
            grid.origin() + ((bounds.min - grid.origin()) / h).map(|c| c.floor()) * h
        } else {
            bounds.min
        };
        let inv = 1.0 / h;
        let keys = &mut self.scratch.sort_keys;
        keys.resize(n, 0);
        keys.par_iter_mut()
            .zip(self.fluid.positions.par_iter())
            .for_each(|(k, p)| {
                let q = (p - origin) * inv;
                *k = morton_code([q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64]);
            });
        // The indices sorted by (key, index): unique, so the unstable sort is deterministic.
        // The keys alone are kept (8 bytes per particle, not a 16-byte key-index pair).
        let perm = &mut self.scratch.permutation;
        perm.clear();
        perm.extend(0..n as u32);
        let keys: &[u64] = keys;
        perm.par_sort_unstable_by_key(|&i| (keys[i as usize], i));
        if perm.iter().enumerate().any(|(i, &p)| p as usize != i) {
            self.fluid.permute(perm);
        }
    }
}

/// Whether a particle at `p` stays: inside the domain (if any) and in no outflow box.
fn stays(domain: Option<&Aabb>, outflow: &[Aabb], p: &Vec3) -> bool {
    domain.is_none_or(|d| d.contains(p)) && !outflow.iter().any(|b| b.contains(p))
}

/// The speed the scene can give the fluid (m/s): the largest of `sqrt(2 |g| H)` with `H`
/// the initial fluid's and boundary's extent along gravity, the fastest initial fluid
/// particle and the fastest emitter.
fn reference_speed(fluid: &Fluid, boundary: &Boundary, emitters: &[Emitter], gravity: Vec3) -> Real {
    let g = gravity.norm();
    let fall = if g > 0.0 {
        let down = gravity / g;
        let heights = fluid.positions.iter().chain(&boundary.positions).map(|p| p.dot(&down));
        let (lo, hi) = heights.fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), h| {
            (lo.min(h), hi.max(h))
        });
        if hi >= lo { (2.0 * g * (hi - lo)).sqrt() } else { 0.0 }
    } else {
        0.0
    };
    let fluid_max = fluid.velocities.iter().map(|v| v.norm()).fold(0.0, Real::max);
    let emitter_max = emitters.iter().map(|e| e.speed_m_s.abs()).fold(0.0, Real::max);
    fall.max(fluid_max).max(emitter_max)
}

/// The box a fluid particle must stay in: the bounds of the initial fluid, boundary, domain
/// and emitter centres, grown by [`ESCAPE_DISTANCE_SUPPORT_RADII`] support radii on every side.
fn resolvable_extent(fluid: &Fluid, boundary: &Boundary, domain: Option<Aabb>, emitters: &[Emitter], h: Real) -> Aabb {
    let centres: Vec<Vec3> = emitters.iter().map(|e| e.center_m).collect();
    let mut all = [
        Aabb::from_points(&fluid.positions),
        Aabb::from_points(&boundary.positions),
        domain,
        Aabb::from_points(&centres),
    ]
    .into_iter()
    .flatten();
    let first = all.next().unwrap_or(Aabb::new(Vec3::zeros(), Vec3::zeros()));
    let scene = all.fold(first, |a, b| Aabb::new(a.min.inf(&b.min), a.max.sup(&b.max)));
    let margin = Vec3::repeat(ESCAPE_DISTANCE_SUPPORT_RADII * h);
    Aabb::new(scene.min - margin, scene.max + margin)
}

fn check_limit(
    strict: bool,
    solver: &'static str,
    stage: &'static str,
    report: &SolveReport,
    step: u64,
) -> Result<(), SimError> {
    if strict && !report.converged {
        return Err(SimError::SolverLimit {
            solver,
            stage,
            iterations: report.iterations,
            error_percent: report.error_percent,
            tolerance_percent: report.tolerance_percent,
            step,
        });
    }
    Ok(())
}

/// Stands in for the pressure solver while the real one is borrowed by the step.
#[derive(Debug)]
struct Placeholder;

impl PressureSolver for Placeholder {
    fn name(&self) -> &'static str {
        "placeholder"
    }
    fn project(&mut self, _ctx: &mut StepContext<'_>) -> Result<SolveReport, SimError> {
        Ok(SolveReport::none())
    }
}
