//! The direct Biot-Savart sum, MCVSPH's hot loop, in interactions (target-vortex pairs) per
//! second. The sizes are the benchmark dam break of `docs/architecture.md` (59 319
//! particles) at 1 % and 4 % samples.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use sph_core::{Real, Vec3};
use sph_turbulence::{BiotSavartSummation, DirectSummation, VortexParticles};
use std::hint::black_box;

fn bench_direct(c: &mut Criterion) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let targets_count = 59_319;
    let targets: Vec<Vec3> = (0..targets_count)
        .map(|_| {
            Vec3::new(
                rng.random::<Real>() * 0.8,
                rng.random::<Real>() * 0.8,
                rng.random::<Real>() * 0.8,
            )
        })
        .collect();
    let mut group = c.benchmark_group("biot_savart_direct");
    group.sample_size(10);
    for samples in [593usize, 2373] {
        let mut vortices = VortexParticles::new();
        for _ in 0..samples {
            let k = rng.random_range(0..targets_count);
            let s = Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
            vortices.push(targets[k], s * 1e-6);
        }
        let mut out = vec![Vec3::zeros(); targets_count];
        group.throughput(Throughput::Elements((targets_count * samples) as u64));
        group.bench_function(format!("{targets_count}_targets_x_{samples}_vortices"), |b| {
            b.iter(|| {
                DirectSummation.velocities(black_box(&vortices), black_box(&targets), 0.02, &mut out);
                black_box(&out);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_direct);
criterion_main!(benches);
