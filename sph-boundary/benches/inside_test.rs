//! The generalised winding-number inside test (Jacobson et al. 2013, with the far-field
//! clusters of Barill et al. 2018) on the shipped Stanford dragon (10 000 triangles, a few
//! holes): preparing the mesh, and classifying 100 000 points of its bounding box, the size
//! of a scene's fluid block carved around an obstacle.

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use sph_boundary::{InsideTest, TriangleMesh};
use sph_core::Vec3;
use std::hint::black_box;

fn dragon() -> TriangleMesh {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../sph-scenes/assets/meshes/dragon.obj");
    TriangleMesh::from_obj_file(path).expect("the shipped dragon loads")
}

fn inside_test(c: &mut Criterion) {
    let mesh = dragon();
    let bounds = mesh.bounds().expect("a non-empty mesh");
    let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
    let points: Vec<Vec3> = (0..100_000)
        .map(|_| {
            let u = Vec3::new(rng.random(), rng.random(), rng.random());
            bounds.min + bounds.extent().component_mul(&u)
        })
        .collect();
    let mut group = c.benchmark_group("dragon");
    group.sample_size(10);
    group.bench_function("prepare", |b| b.iter(|| black_box(InsideTest::new(&mesh))));
    let test = InsideTest::new(&mesh);
    group.bench_function("inside_100k_points", |b| b.iter(|| black_box(test.inside(&points))));
    group.finish();
}

criterion_group!(benches, inside_test);
criterion_main!(benches);
