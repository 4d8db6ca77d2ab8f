//! `sph run dam-break` with DFSPH, and the same column at half its resolution with WCSPH: the
//! whole run has finite metrics and its total energy never rises above its initial value (a
//! rise in a closed, undriven scene is a bug: docs/methods.md section 12). WCSPH's stiff time
//! step makes the full-resolution run (12 800 particles, 0.26 s) take three times DFSPH's;
//! at 20 particles across the column (1 600 particles) the run is the same experiment, about
//! ten times cheaper (11 s against 111 s).

use sph_scenes::builtin::{MARTIN_MOYCE_PARTICLES_ACROSS, martin_moyce_dam_break};
use sph_scenes::runner::{RunOptions, run_scene};
use sph_scenes::scene::{MethodSpec, Scene};
use sph_scenes::{MethodRegistry, build_scene, builtin_scene};

fn whole_run(solver: &str, mut scene: Scene) {
    let registry = MethodRegistry::with_builtins();
    scene.pressure = MethodSpec::named(solver);
    let mut built = build_scene(&scene, &registry).unwrap();
    let duration = scene.duration_s as f64;
    let summary = run_scene(&mut built, &RunOptions::in_memory(duration, None), |_, _| {}).unwrap();
    assert!(summary.simulated_s >= duration * (1.0 - 1e-9));
    let e0 = summary.initial.total_energy;
    for m in &summary.metrics {
        assert!(m.is_finite(), "{solver}: non-finite metrics at step {}", m.step);
        assert!(
            m.total_energy <= e0 * (1.0 + 1e-6),
            "{solver}: total energy {} above its initial value {e0} at step {} (t = {} s)",
            m.total_energy,
            m.step,
            m.time
        );
    }
    assert_eq!(summary.removed_particles, 0, "{solver}: particles left the tank");
}

#[test]
fn dfsph_dam_break_energy_never_rises() {
    whole_run("dfsph", builtin_scene("dam-break").unwrap());
}

#[test]
fn wcsph_dam_break_energy_never_rises_at_half_resolution() {
    whole_run("wcsph", martin_moyce_dam_break(MARTIN_MOYCE_PARTICLES_ACROSS / 2));
}
