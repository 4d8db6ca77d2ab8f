//! One measured run of `cargo xtask bench`: a scene with one pressure solver and one
//! turbulence model for a fixed simulated time, advanced in blocks that take turns with the
//! round's other configurations, with the step's phase profile and the size of the pair
//! lists.

use sph_core::StepTimings;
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

/// One configuration's run, advanced in blocks of simulated time so that the configurations
/// of a round take turns (`cargo xtask bench --blocks`): each samples the machine over the
/// whole round instead of a few seconds of it, which is what a ratio between two of them
/// needs on a machine whose speed drifts. The first step of each block, which starts with the
/// caches holding another configuration's data, is taken but not timed.
pub struct Run {
    built: sph_scenes::BuiltScene,
    particles: usize,
    boundary_particles: usize,
    steps: u64,
    timed_steps: u64,
    timed_ms: f64,
    density_iterations: f64,
    divergence_iterations: f64,
    profile: StepTimings,
    model_counters: Vec<(&'static str, f64)>,
}

impl Run {
    /// Builds `scene` with `pressure` and `turbulence` (registry names), in the current rayon
    /// pool.
    pub fn new(registry: &MethodRegistry, scene: &Scene, pressure: &str, turbulence: &str) -> Result<Self, SceneError> {
        let mut scene = scene.clone();
        if scene.pressure.kind != pressure {
            scene.pressure = MethodSpec::named(pressure);
        }
        scene.turbulence = MethodSpec::named(turbulence);
        let built = build_scene(&scene, registry)?;
        let particles = built.simulation.fluid.len();
        let boundary_particles = built.simulation.boundary.len();
        Ok(Self {
            built,
            particles,
            boundary_particles,
            steps: 0,
            timed_steps: 0,
            timed_ms: 0.0,
            density_iterations: 0.0,
            divergence_iterations: 0.0,
            profile: StepTimings::default(),
            model_counters: Vec::new(),
        })
    }

    /// Steps until the simulated time reaches `until_s`, in the current rayon pool, timing
    /// every step but the first of the call.
    pub fn advance_to(&mut self, until_s: f64) -> Result<(), SceneError> {
        let mut first = true;
        loop {
            let sim = &mut self.built.simulation;
            if sim.time() >= until_s * (1.0 - 1e-9) {
                return Ok(());
            }
            let m = sim.step()?;
            self.steps += 1;
            self.density_iterations += m.pressure_iterations as f64;
            self.divergence_iterations += m.divergence_iterations as f64;
            for (name, value) in sim.turbulence_model().counters() {
                match self.model_counters.iter_mut().find(|(n, _)| *n == name) {
                    Some((_, v)) => *v += value,
                    None => self.model_counters.push((name, value)),
                }
            }
            if !first {
                self.timed_steps += 1;
                self.timed_ms += m.step_ms;
                let t = sim.last_timings();
                for (sum, value) in phases_mut(&mut self.profile).into_iter().zip(phases(&t)) {
                    *sum += value;
                }
            }
            first = false;
        }
    }

    /// The measurement: per-step means over the timed steps (the iteration counts and the
    /// model's counters over all of them); the wall time is that mean times the steps.
    pub fn finish(self) -> Measured {
        let timed = self.timed_steps.max(1) as f64;
        let mut profile = self.profile;
        for slot in phases_mut(&mut profile) {
            *slot /= timed;
        }
        let n = self.steps.max(1) as f64;
        let mean_ms_per_step = self.timed_ms / timed;
        let sim = &self.built.simulation;
        let nb = &sim.neighbors;
        Measured {
            particles: self.particles,
            boundary_particles: self.boundary_particles,
            steps: self.steps,
            simulated_s: sim.time(),
            wall_s: mean_ms_per_step * 1e-3 * self.steps as f64,
            mean_density_iterations: self.density_iterations / n,
            mean_divergence_iterations: self.divergence_iterations / n,
            mean_ms_per_step,
            profile,
            model_counters: self.model_counters.iter().map(|(k, v)| (*k, v / n)).collect(),
            fluid_pairs: nb.fluid.num_pairs(),
            boundary_pairs: nb.boundary.num_pairs(),
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A run advanced in blocks covers the whole duration, counts every step and times all
    /// but the first of each block.
    #[test]
    fn blocks_cover_the_duration_and_skip_each_first_step() {
        let registry = MethodRegistry::with_builtins();
        let scene = sph_scenes::builtin::builtin("hydrostatic")
            .unwrap()
            .scene_with_fluid_particles(1000, "test")
            .unwrap();
        let mut run = Run::new(&registry, &scene, "dfsph", "none").unwrap();
        let blocks = 3;
        let duration = 0.03;
        for b in 1..=blocks {
            run.advance_to(duration * b as f64 / blocks as f64).unwrap();
        }
        let (steps, timed) = (run.steps, run.timed_steps);
        assert!(steps > 2 * blocks as u64, "{steps} steps");
        assert_eq!(timed, steps - blocks as u64);
        let m = run.finish();
        assert!(m.simulated_s >= duration * (1.0 - 1e-9), "{}", m.simulated_s);
        assert_eq!(m.steps, steps);
        assert!(m.mean_ms_per_step > 0.0);
        assert!((m.wall_s - m.mean_ms_per_step * 1e-3 * steps as f64).abs() < 1e-12);
        assert!(m.mean_density_iterations >= 1.0);
    }
}
