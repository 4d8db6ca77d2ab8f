//! Reproducibility: the same scene and seed give bit-identical metrics with 1 and 2
//! threads; another seed gives other metrics (MCVSPH draws its samples from the seed).

use sph_core::StepMetrics;
use sph_scenes::runner::{RunOptions, run_scene};
use sph_scenes::scene::MethodSpec;
use sph_scenes::{MethodRegistry, build_scene, builtin_scene};

fn run(pressure: &str, model: &str, seed: u64, threads: usize, steps: u64) -> Vec<StepMetrics> {
    let registry = MethodRegistry::with_builtins();
    let mut scene = builtin_scene("dam-break").unwrap();
    scene.pressure = MethodSpec::named(pressure);
    scene.turbulence = MethodSpec::named(model);
    scene
        .turbulence
        .params
        .insert("sampling".into(), serde_json::json!({ "seed": seed }));
    if model != "mcvsph" {
        scene.turbulence.params.clear();
    }
    scene.seed = seed;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut built = build_scene(&scene, &registry).unwrap();
        run_scene(
            &mut built,
            &RunOptions::in_memory(f64::INFINITY, Some(steps)),
            |_, _| {},
        )
        .unwrap()
        .metrics
    })
}

/// Everything but the wall time.
fn physics(m: &StepMetrics) -> [u64; 12] {
    [
        m.step,
        m.time.to_bits(),
        m.dt.to_bits(),
        m.fluid_particles as u64,
        m.kinetic_energy.to_bits(),
        m.potential_energy.to_bits(),
        m.kinetic_fraction.to_bits(),
        m.vorticity_mean.to_bits(),
        m.density_error_avg_percent.to_bits(),
        m.density_error_max_percent.to_bits(),
        m.pressure_iterations as u64,
        m.divergence_iterations as u64,
    ]
}

#[test]
fn mcvsph_metrics_are_bit_identical_for_1_and_2_threads_and_differ_between_seeds() {
    let one = run("dfsph", "mcvsph", 11, 1, 40);
    let two = run("dfsph", "mcvsph", 11, 2, 40);
    assert_eq!(one.len(), two.len());
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(physics(a), physics(b), "step {}", a.step);
    }
    let other = run("dfsph", "mcvsph", 12, 2, 40);
    let differs = one.iter().zip(&other).any(|(a, b)| physics(a) != physics(b));
    assert!(differs, "two seeds gave identical runs");
}

#[test]
fn every_pressure_solver_is_thread_count_independent() {
    for solver in ["dfsph", "iisph", "wcsph"] {
        let one = run(solver, "none", 0, 1, 25);
        let two = run(solver, "none", 0, 2, 25);
        for (a, b) in one.iter().zip(&two) {
            assert_eq!(physics(a), physics(b), "{solver}: step {}", a.step);
        }
    }
}
