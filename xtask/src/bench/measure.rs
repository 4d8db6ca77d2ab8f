//! One measured run of `cargo xtask bench`: a scene with one pressure solver and one
//! turbulence model for a fixed simulated time (or a fixed number of steps), in the calling
//! thread's rayon pool, with the step's phase profile and the size of the pair lists.

use sph_core::StepTimings;
use sph_scenes::runner::{RunOptions, run_scene};
use sph_scenes::scene::MethodSpec;
use sph_scenes::{MethodRegistry, Scene, SceneError, build_scene};

/// Bytes of one cached fluid pair: neighbour index (u32) and `grad W` (4 + 12 with `f32`; the
/// fluid list keeps no `W`, `sph_core::PairList::kernel`).
pub const FLUID_PAIR_BYTES: usize = std::mem::size_of::<u32>() + std::mem::size_of::<sph_core::Vec3>();
/// Bytes of one cached boundary pair: index, `W` and `grad W` (4 + 4 + 12 with `f32`).
pub const BOUNDARY_PAIR_BYTES: usize = FLUID_PAIR_BYTES + std::mem::size_of::<sph_core::Real>();

/// One measured configuration.
#[derive(Debug, Clone)]
pub struct Measured {
    /// Fluid particles at the start.
    pub particles: usize,
    /// Boundary particles.
    pub boundary_particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time covered (s).
    pub simulated_s: f64,
    /// Wall time of the steps (s).
    pub wall_s: f64,
    /// Mean density-solve iterations per step.
    pub mean_density_iterations: f64,
    /// Mean divergence-solve iterations per step.
    pub mean_divergence_iterations: f64,
    /// Mean wall time per step (ms).
    pub mean_ms_per_step: f64,
    /// Mean time per step in each phase (ms).
    pub profile: StepTimings,
    /// The model's counters, mean per step.
    pub model_counters: Vec<(&'static str, f64)>,
    /// Fluid-fluid pairs at the end of the run.
    pub fluid_pairs: usize,
    /// Fluid-boundary pairs at the end of the run.
    pub boundary_pairs: usize,
}

impl Measured {
    /// Fluid particle-steps per second of wall time.
    pub fn particle_steps_per_s(&self) -> f64 {
        self.particles as f64 * self.steps as f64 / self.wall_s.max(1e-12)
    }

    /// Bytes of the cached pair lists (fluid and boundary pairs) at the end of the run.
    pub fn pair_bytes(&self) -> usize {
        self.fluid_pairs * FLUID_PAIR_BYTES + self.boundary_pairs * BOUNDARY_PAIR_BYTES
    }
}

/// Runs `scene` with `pressure` and `turbulence` (registry names) for `duration_s` simulated
/// seconds (every configuration covers the same stretch of the flow, so per-step figures
/// compare like with like), in the current rayon pool.
pub fn measure(
    registry: &MethodRegistry,
    scene: &Scene,
    pressure: &str,
    turbulence: &str,
    duration_s: f64,
) -> Result<Measured, SceneError> {
    let mut scene = scene.clone();
    if scene.pressure.kind != pressure {
        scene.pressure = MethodSpec::named(pressure);
    }
    scene.turbulence = MethodSpec::named(turbulence);
    let mut built = build_scene(&scene, registry)?;
    let particles = built.simulation.fluid.len();
    let boundary_particles = built.simulation.boundary.len();
    let mut profile = StepTimings::default();
    let opts = RunOptions::in_memory(duration_s, None);
    let summary = run_scene(&mut built, &opts, |sim, _| {
        let t = sim.last_timings();
        for (sum, value) in phases_mut(&mut profile).into_iter().zip(phases(&t)) {
            *sum += value;
        }
    })?;
    let n = summary.steps.max(1) as f64;
    for slot in phases_mut(&mut profile) {
        *slot /= n;
    }
    let mean = |f: fn(&sph_core::StepMetrics) -> f64| summary.metrics.iter().skip(1).map(f).sum::<f64>() / n;
    let nb = &built.simulation.neighbors;
    Ok(Measured {
        particles,
        boundary_particles,
        steps: summary.steps,
        simulated_s: summary.simulated_s,
        wall_s: summary.wall_s,
        mean_density_iterations: mean(|m| m.pressure_iterations as f64),
        mean_divergence_iterations: mean(|m| m.divergence_iterations as f64),
        mean_ms_per_step: mean(|m| m.step_ms),
        profile,
        model_counters: summary.model_counters.iter().map(|(k, v)| (*k, v / n)).collect(),
        fluid_pairs: nb.fluid.num_pairs(),
        boundary_pairs: nb.boundary.num_pairs(),
    })
}

/// The phases of a profile, in the report's column order.
pub fn phases(t: &StepTimings) -> [f64; 8] {
    [
        t.neighbors_ms,
        t.prepare_ms,
        t.divergence_ms,
        t.forces_ms,
        t.turbulence_ms,
        t.projection_ms,
        t.advance_ms,
        t.diagnostics_ms,
    ]
}

fn phases_mut(t: &mut StepTimings) -> [&mut f64; 8] {
    [
        &mut t.neighbors_ms,
        &mut t.prepare_ms,
        &mut t.divergence_ms,
        &mut t.forces_ms,
        &mut t.turbulence_ms,
        &mut t.projection_ms,
        &mut t.advance_ms,
        &mut t.diagnostics_ms,
    ]
}

/// The names of [`phases`]' entries.
pub const PHASE_NAMES: [&str; 8] = [
    "neighbours + density",
    "prepare",
    "divergence solve",
    "forces + prediction",
    "turbulence model",
    "density solve",
    "advance",
    "vorticity + pair sums + diagnostics",
];
