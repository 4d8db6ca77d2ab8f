//! `Simulation::refresh`: after code outside the step changes the velocities, the vorticity
//! and the pair sums the next step starts from describe the new state (they are measured at
//! the end of each step, so without the refresh they describe the old one).

use sph_core::operators::{BoundaryField, curl};
use sph_core::{Real, Simulation, Vec3};
use sph_scenes::{MethodRegistry, build_scene, builtin_scene};

/// The density rate `V0 sum_j (v_i - v_j) . grad W_ij + sum_b V_b (v_i - v_b) . grad W_ib`
/// of each particle, from the lists.
fn density_rates(sim: &Simulation) -> Vec<Real> {
    let (nb, v, v0) = (&sim.neighbors, &sim.fluid.velocities, sim.fluid.rest_volume());
    let (vb, volb) = (&sim.boundary.velocities, &sim.boundary.volumes);
    (0..sim.fluid.len())
        .map(|i| {
            let fluid: Real = nb
                .fluid
                .range(i)
                .map(|k| (v[i] - v[nb.fluid.indices[k] as usize]).dot(&nb.fluid.gradients[k]))
                .sum();
            let walls: Real = nb
                .boundary
                .range(i)
                .map(|k| {
                    let b = nb.boundary.indices[k] as usize;
                    volb[b] * (v[i] - vb[b]).dot(&nb.boundary.gradients[k])
                })
                .sum();
            v0 * fluid + walls
        })
        .collect()
}

#[test]
fn refresh_measures_the_state_that_code_outside_the_step_changed() {
    let registry = MethodRegistry::with_builtins();
    let scene = builtin_scene("hydrostatic").expect("built-in scene");
    let mut sim = build_scene(&scene, &registry).expect("scene builds").simulation;
    for _ in 0..3 {
        sim.step().expect("step");
    }
    // A swirl about the tank's vertical axis.
    let omega = Vec3::new(0.0, 2.0, 0.0);
    let centre = Vec3::new(0.16, 0.0, 0.16);
    for i in 0..sim.fluid.len() {
        let x = sim.fluid.positions[i];
        sim.fluid.velocities[i] = omega.cross(&(x - centre));
    }
    let stale = density_rates(&sim)
        .iter()
        .zip(&sim.pair_sums().density_rate)
        .any(|(a, b)| (a - b).abs() > 1e-3 * a.abs().max(1.0));
    assert!(stale, "the sums of the last step describe the old velocities");

    sim.refresh();
    let mut expected = vec![Vec3::zeros(); sim.fluid.len()];
    curl(
        &sim.fluid,
        &sim.neighbors,
        &sim.fluid.velocities,
        Some(BoundaryField::velocities(&sim.boundary)),
        &mut expected,
    );
    assert_eq!(sim.fluid.vorticity, expected);
    let direct = density_rates(&sim);
    let scale = direct.iter().fold(0.0 as Real, |m, d| m.max(d.abs()));
    for (i, (a, b)) in direct.iter().zip(&sim.pair_sums().density_rate).enumerate() {
        assert!((a - b).abs() <= 1e-5 * scale.max(1.0), "particle {i}: {a} vs {b}");
    }
    // The interior spins at about 2 Omega (the lattice factor aside).
    let mean_wy: Real = sim.fluid.vorticity.iter().map(|w| w.y).sum::<Real>() / sim.fluid.len() as Real;
    assert!(mean_wy > 2.0 && mean_wy < 5.0, "mean vorticity {mean_wy}");
    sim.step().expect("the next step runs from the refreshed state");
}
