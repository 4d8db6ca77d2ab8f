//! `sph run dam-break` with DFSPH and with WCSPH: the whole run has finite metrics and its
//! total energy never rises above its initial value (a rise in a closed, undriven scene is a
//! bug: docs/methods.md section 12).

use sph_scenes::runner::{RunOptions, run_scene};
use sph_scenes::scene::MethodSpec;
use sph_scenes::{MethodRegistry, build_scene, builtin_scene};

fn whole_run(solver: &str) {
    let registry = MethodRegistry::with_builtins();
    let mut scene = builtin_scene("dam-break").unwrap();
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
    whole_run("dfsph");
}

#[test]
fn wcsph_dam_break_energy_never_rises() {
    whole_run("wcsph");
}
