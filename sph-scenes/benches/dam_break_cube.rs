//! Criterion benches of the hot kernels on the benchmark scene `dam-break-cube` (59 319
//! fluid particles): the neighbour search with cached kernel gradients, the density pass,
//! and one whole DFSPH step.

use criterion::{Criterion, criterion_group, criterion_main};
use sph_core::operators::compute_densities;
use sph_scenes::{MethodRegistry, build_scene, builtin_scene};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let registry = MethodRegistry::with_builtins();
    let scene = builtin_scene("dam-break-cube").expect("built-in scene");
    let mut built = build_scene(&scene, &registry).expect("the benchmark scene builds");
    // A few steps so that the state is a real one (warm starts, reordered particles).
    for _ in 0..5 {
        built.simulation.step().expect("step");
    }
    let sim = &mut built.simulation;
    let mut group = c.benchmark_group("dam-break-cube");
    group.sample_size(20);
    let kernel = *sim.kernel();
    group.bench_function("neighbour_search", |b| {
        b.iter(|| {
            sim.neighbors
                .update(&sim.fluid.positions, &sim.boundary.positions, &kernel);
            black_box(sim.neighbors.fluid.num_pairs())
        })
    });
    group.bench_function("density", |b| {
        b.iter(|| {
            compute_densities(&mut sim.fluid, &sim.boundary, &sim.neighbors, kernel.w_zero());
            black_box(sim.fluid.densities[0])
        })
    });
    group.bench_function("dfsph_step", |b| {
        b.iter(|| black_box(sim.step().expect("step").total_energy))
    });
    group.finish();
}

criterion_group!(dam_break_cube, benches);
criterion_main!(dam_break_cube);
