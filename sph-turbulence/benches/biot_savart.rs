//! The direct Biot-Savart sum, MCVSPH's hot loop, in interactions (target-vortex pairs) per
//! second. The sizes are the benchmark dam break of `docs/architecture.md` (59 319
//! particles) at 1 % and 4 % samples, with each build of the direct sum this CPU runs
//! (`avx2` or `portable`, and `avx512`).
//!
//! The group `biot_savart_tree` compares the direct sum with the target-clustered local
//! expansions and the Barnes-Hut tree code at their defaults: 600, 2 400 and 6 000 vortices at 60 000 targets (MCVSPH's 1 %, 4 % and 10 %),
//! and N vortices at N targets for
//! N = 10 000 and 60 000 (the full Biot-Savart baseline, every particle a vortex).
//!
//! The group `biot_savart_two_levels` compares the local expansions in one level and in two
//! at MCVSPH's 1 % of 300 763 targets (a jittered lattice, the scaling table's size), where
//! the default takes two levels.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use sph_core::{Real, Vec3};
use sph_turbulence::{
    BarnesHutSummation, BiotSavartSummation, DirectSummation, LocalExpansionSummation, VortexParticles,
};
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
        // Each build this CPU runs, the widest last (AVX-512 where there is one).
        let mut sums = vec![DirectSummation::at_most_avx2()];
        if DirectSummation::new().build() != sums[0].build() {
            sums.push(DirectSummation::new());
        }
        for mut sum in sums {
            let name = format!("{targets_count}_targets_x_{samples}_vortices_{}", sum.build().name());
            group.bench_function(name, |b| {
                b.iter(|| {
                    sum.velocities(black_box(&vortices), black_box(&targets), 0.02, &mut out);
                    black_box(&out);
                })
            });
        }
    }
    group.finish();
}

/// `count` points uniform in a cube of 0.8 m.
fn random_points(rng: &mut rand_pcg::Pcg64, count: usize) -> Vec<Vec3> {
    (0..count)
        .map(|_| {
            Vec3::new(
                rng.random::<Real>() * 0.8,
                rng.random::<Real>() * 0.8,
                rng.random::<Real>() * 0.8,
            )
        })
        .collect()
}

fn bench_tree(c: &mut Criterion) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2);
    let mut group = c.benchmark_group("biot_savart_tree");
    group.sample_size(10);
    for (vortex_count, target_count) in [
        (600usize, 60_000usize),
        (2_400, 60_000),
        (6_000, 60_000),
        (10_000, 10_000),
        (60_000, 60_000),
    ] {
        let targets = random_points(&mut rng, target_count);
        let mut vortices = VortexParticles::new();
        for k in 0..vortex_count {
            // At the targets: a random subset, or every one.
            let i = if vortex_count == target_count {
                k
            } else {
                rng.random_range(0..target_count)
            };
            let s = Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
            vortices.push(targets[i], s * 1e-6);
        }
        let mut out = vec![Vec3::zeros(); target_count];
        group.throughput(Throughput::Elements((target_count * vortex_count) as u64));
        let mut summations: [Box<dyn BiotSavartSummation>; 3] = [
            Box::new(DirectSummation::new()),
            Box::new(LocalExpansionSummation::default()),
            Box::new(BarnesHutSummation::default()),
        ];
        for summation in &mut summations {
            let name = format!("{}/{vortex_count}_vortices_x_{target_count}_targets", summation.name());
            group.bench_function(name, |b| {
                b.iter(|| {
                    summation.velocities(black_box(&vortices), black_box(&targets), 0.02, &mut out);
                    black_box(&out);
                })
            });
        }
    }
    group.finish();
}

fn bench_two_levels(c: &mut Criterion) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let mut group = c.benchmark_group("biot_savart_two_levels");
    group.sample_size(10);
    let (side, spacing): (usize, Real) = (67, 0.02);
    let mut targets = Vec::with_capacity(side * side * side);
    for i in 0..side {
        for j in 0..side {
            for k in 0..side {
                let jitter = Vec3::new(rng.random(), rng.random(), rng.random()) * (0.1 * spacing);
                targets.push(Vec3::new(i as Real, j as Real, k as Real) * spacing + jitter);
            }
        }
    }
    let n = targets.len();
    let mut vortices = VortexParticles::new();
    for _ in 0..n / 100 {
        let s = Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
        vortices.push(targets[rng.random_range(0..n)], s * 1e-6);
    }
    let mut out = vec![Vec3::zeros(); n];
    group.throughput(Throughput::Elements((n * vortices.len()) as u64));
    for (label, from) in [("one_level", usize::MAX), ("two_levels", 1)] {
        let mut sum = LocalExpansionSummation::default().with_two_levels_from(from);
        group.bench_function(format!("{label}/{}_vortices_x_{n}_targets", vortices.len()), |b| {
            b.iter(|| {
                sum.velocities(black_box(&vortices), black_box(&targets), 2.0 * spacing, &mut out);
                black_box(&out);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_direct, bench_tree, bench_two_levels);
criterion_main!(benches);
