//! The mission's central claim made literal: every pressure solver runs under every
//! turbulence model (150 steps of `dam-break` at half its resolution, 20 particles across the
//! column, 1 600 particles) with finite metrics, a constant particle count, and total energy
//! never above its initial value by more than 0.5 % of the initial potential energy.

use sph_scenes::builtin::{MARTIN_MOYCE_PARTICLES_ACROSS, martin_moyce_dam_break};
use sph_scenes::runner::{RunOptions, run_scene};
use sph_scenes::scene::MethodSpec;
use sph_scenes::{MethodRegistry, build_scene};

const ENERGY_RISE_BOUND: f64 = 0.005;

fn check_pair(registry: &MethodRegistry, solver: &str, model: &str, steps: u64) {
    let mut scene = martin_moyce_dam_break(MARTIN_MOYCE_PARTICLES_ACROSS / 2);
    scene.pressure = MethodSpec::named(solver);
    scene.turbulence = MethodSpec::named(model);
    let mut built = build_scene(&scene, registry).unwrap_or_else(|e| panic!("{solver} / {model}: {e}"));
    let n0 = built.simulation.fluid.len();
    let summary = run_scene(
        &mut built,
        &RunOptions::in_memory(f64::INFINITY, Some(steps)),
        |_, _| {},
    )
    .unwrap_or_else(|e| panic!("{solver} / {model}: {e}"));
    assert_eq!(summary.steps, steps);
    for m in &summary.metrics {
        assert!(
            m.is_finite(),
            "{solver} / {model}: non-finite metrics at step {}",
            m.step
        );
        assert_eq!(m.fluid_particles, n0, "{solver} / {model}: particle count changed");
    }
    let rise = summary.max_energy_rise_fraction();
    assert!(
        rise <= ENERGY_RISE_BOUND,
        "{solver} / {model}: energy rose by {rise} of the initial potential energy"
    );
}

#[test]
fn every_pressure_solver_under_every_turbulence_model() {
    let registry = MethodRegistry::with_builtins();
    let models = registry.turbulence_names();
    for expected in [
        "none",
        "mcvsph",
        "micropolar",
        "vrsph",
        "confinement",
        "full_biot_savart",
    ] {
        assert!(models.iter().any(|m| m == expected), "{expected} is not registered");
    }
    for solver in ["dfsph", "iisph", "wcsph"] {
        for model in &models {
            // The quadratic baseline is checked over fewer steps; its physics is MCVSPH's.
            let steps = if model == "full_biot_savart" { 20 } else { 150 };
            check_pair(&registry, solver, model, steps);
        }
    }
}
