//! Akinci boundary particles on a triangle mesh (Akinci et al. 2012, "Versatile rigid-fluid
//! coupling for incompressible SPH"; docs/methods.md section 3): the surface is covered
//! uniformly at a spacing close to `d`, one particle per `d^2` of area like the analytic
//! samplers of `sampling.rs`, so a mesh sphere reads the same Akinci volumes as
//! [`crate::sample_sphere`].
//!
//! The first layer is made in three deterministic steps:
//! 1. `5 N` candidates, area-weighted uniform random points from a PCG-64 with a fixed seed
//!    (`N = round(A / d^2)`);
//! 2. weighted sample elimination (Yuksel 2015, "Sample elimination for generating Poisson
//!    disk sample sets") down to `N`: the candidate with the most close neighbours goes first;
//! 3. relaxation sweeps: every particle is pushed away from its neighbours within 1.5 times
//!    the hexagonal spacing, in the plane of its triangle, and projected back onto the
//!    nearest point of the mesh (all particles at once, from the previous sweep's positions).
//!
//! Each inner layer `k = 1, 2, ...` moves the first layer `k d` along the inward face
//! normals, keeps a particle only where the mesh's generalised winding number says it is
//! inside and where it is at least `(k - 1/2) d` from the surface (so inner layers of thin
//! parts stop at the mid-surface instead of crossing to the other side), and drops a particle
//! within `0.6 d` of one kept before it (where inner layers converge, at edges and in curved
//! parts). Open meshes have no inside, so they get one layer only.
//!
//! Every step is sequential or a per-particle parallel map over the previous state: the
//! result does not depend on the thread count.

use super::TriangleMesh;
use super::bvh::{TriangleBvh, V3, corners, double_area_vector};
use super::inside::{FAR_FIELD_BETA, InsideTest};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use sph_core::grid::UniformGrid;
use sph_core::{Real, SimError, Vec3};
use std::collections::{BinaryHeap, HashMap};

/// The seed of the candidate points: fixed, so sampling is reproducible.
const SEED: u64 = 0xA4C1_2012;
/// Candidates per final particle.
const CANDIDATES_PER_PARTICLE: usize = 5;
/// The relaxation after the elimination.
#[derive(Clone, Copy, Debug)]
struct Relaxation {
    /// Sweeps.
    sweeps: usize,
    /// The neighbour radius in hexagonal spacings.
    radius: f64,
    /// The step in hexagonal spacings per unit push.
    step: f64,
    /// The largest move of one sweep in hexagonal spacings.
    max_move: f64,
    /// Particles per `d^2` of area.
    density: f64,
}

const RELAXATION: Relaxation = Relaxation {
    sweeps: 100,
    radius: 1.5,
    step: 0.5,
    max_move: 0.2,
    density: 1.08,
};
/// Inner-layer particles closer than this many spacings to one kept before are dropped.
const INNER_MIN_SEPARATION: f64 = 0.6;

/// Akinci boundary particles on the surface of `mesh` at a spacing close to `spacing_m` (`d`;
/// Akinci et al. 2012, docs/methods.md section 3): one particle per `d^2` of area, uniform
/// over the surface (nearest-neighbour distances within 15 % of `d` on smooth and flat
/// parts), in `layers` layers (at least one), each further layer `d` further inward along the
/// face normals, clipped where it would pass the mid-surface of thin parts or leave the mesh.
/// The first layer comes first in the result, then each inner layer.
///
/// Deterministic (a fixed seed) and independent of the thread count. An empty mesh or one of
/// zero area gives no particles; a mesh that is not closed gets only its first layer where
/// its winding number stays below 1/2. A `spacing_m` that is not positive and finite, or a
/// triangle that indexes a missing vertex, is [`SimError::InvalidConfig`] naming it.
pub fn sample_mesh_surface(mesh: &TriangleMesh, spacing_m: Real, layers: usize) -> Result<Vec<Vec3>, SimError> {
    if !(spacing_m.is_finite() && spacing_m > 0.0) {
        return Err(SimError::invalid("spacing_m", spacing_m, "a positive number of metres"));
    }
    let n = mesh.vertices.len();
    if let Some(t) = mesh.triangles.iter().position(|t| t.iter().any(|&v| v as usize >= n)) {
        return Err(SimError::invalid(
            format!("triangles[{t}]"),
            format!("{:?}", mesh.triangles[t]),
            format!("vertex indices below the vertex count ({n})"),
        ));
    }
    Ok(sample_layers(mesh, spacing_m, layers)
        .into_iter()
        .flatten()
        .map(|p| p.map(|c| c as Real))
        .collect())
}

/// The particles of [`sample_mesh_surface`], one list per layer.
pub(crate) fn sample_layers(mesh: &TriangleMesh, spacing_m: Real, layers: usize) -> Vec<Vec<V3>> {
    sample_layers_with(mesh, spacing_m, layers, &RELAXATION)
}

fn sample_layers_with(mesh: &TriangleMesh, spacing_m: Real, layers: usize, relaxation: &Relaxation) -> Vec<Vec<V3>> {
    assert!(
        spacing_m.is_finite() && spacing_m > 0.0,
        "sample_mesh_surface: spacing_m must be positive, got {spacing_m}"
    );
    let tris: Vec<[V3; 3]> = mesh.triangles.iter().map(|t| corners(mesh, t)).collect();
    let area_vectors: Vec<V3> = tris.iter().map(double_area_vector).collect();
    let areas: Vec<f64> = area_vectors.iter().map(|a| 0.5 * a.norm()).collect();
    let total: f64 = areas.iter().sum();
    if tris.is_empty() || total.is_nan() || total <= 0.0 {
        return Vec::new();
    }
    let normals: Vec<V3> = area_vectors
        .iter()
        .map(|a| a.try_normalize(0.0).unwrap_or_else(V3::zeros))
        .collect();
    let d = spacing_m as f64;
    let n = ((relaxation.density * total / (d * d)).round() as usize).max(1);
    // The spacing of a hexagonal arrangement of n points on the area.
    let hex = (2.0 * total / (3f64.sqrt() * n as f64)).sqrt();

    let candidates = random_surface_points(&tris, &areas, total, CANDIDATES_PER_PARTICLE * n);
    let mut first: Vec<(V3, u32)> = eliminate(&candidates, n, total)
        .into_iter()
        .map(|i| candidates[i])
        .collect();
    let bvh = TriangleBvh::new(mesh);
    for _ in 0..relaxation.sweeps {
        first = relax(&first, &bvh, &normals, hex, relaxation);
    }

    let mut out = vec![first.iter().map(|p| p.0).collect::<Vec<V3>>()];
    if layers > 1 {
        let test = InsideTest::new(mesh);
        for k in 1..layers {
            let depth = k as f64 * d;
            let min_dist = (k as f64 - 0.5) * d;
            let shifted: Vec<V3> = first
                .par_iter()
                .filter_map(|&(p, t)| {
                    let q = p - normals[t as usize] * depth;
                    let far_enough = bvh.closest(&q).is_some_and(|c| c.dist2 >= min_dist * min_dist);
                    (far_enough && test.winding_number_f64(&q, FAR_FIELD_BETA) > 0.5).then_some(q)
                })
                .collect();
            let layer = thin(&shifted, INNER_MIN_SEPARATION * d);
            if layer.is_empty() {
                break;
            }
            out.push(layer);
        }
    }
    out
}

/// `count` uniform random points on the surface (area-weighted), each with its triangle.
fn random_surface_points(tris: &[[V3; 3]], areas: &[f64], total: f64, count: usize) -> Vec<(V3, u32)> {
    let mut cumulative = Vec::with_capacity(areas.len());
    let mut s = 0.0;
    for a in areas {
        s += a;
        cumulative.push(s);
    }
    let mut rng = Pcg64::seed_from_u64(SEED);
    (0..count)
        .map(|_| {
            let u = rng.random::<f64>() * total;
            let t = cumulative.partition_point(|&c| c <= u).min(tris.len() - 1);
            let (r1, r2) = (rng.random::<f64>().sqrt(), rng.random::<f64>());
            let tri = &tris[t];
            let p = tri[0] * (1.0 - r1) + tri[1] * (r1 * (1.0 - r2)) + tri[2] * (r1 * r2);
            (p, t as u32)
        })
        .collect()
}

fn to_real(points: impl Iterator<Item = V3>) -> Vec<Vec3> {
    points.map(|p| p.map(|c| c as Real)).collect()
}

/// For every point, its neighbours within `radius` (other than itself) with their distances,
/// in the grid's fixed order.
fn neighbours(points: &[V3], radius: f64) -> Vec<Vec<(u32, f64)>> {
    let real = to_real(points.iter().copied());
    let mut grid = UniformGrid::default();
    // A hair wider than the radius, so that rounding to Real cannot lose a pair.
    grid.build(&real, (radius * (1.0 + 1e-4)) as Real);
    let r2 = radius * radius;
    (0..points.len())
        .into_par_iter()
        .map(|i| {
            let mut list = Vec::new();
            grid.for_each_candidate(grid.raw_coords(&real[i]), |j| {
                if j as usize != i {
                    let d2 = (points[i] - points[j as usize]).norm_squared();
                    if d2 < r2 {
                        list.push((j, d2.sqrt()));
                    }
                }
            });
            list
        })
        .collect()
}

/// Weighted sample elimination (Yuksel 2015) of `candidates` down to `target` points on a
/// surface of area `area`: the indices kept, ascending.
fn eliminate(candidates: &[(V3, u32)], target: usize, area: f64) -> Vec<usize> {
    let m = candidates.len();
    if target >= m {
        return (0..m).collect();
    }
    // Yuksel's r_max for a 2D domain and his weight limit r_min (gamma 1.5, beta 0.65).
    let r_max = (area / (2.0 * 3f64.sqrt() * target as f64)).sqrt();
    let r_min = r_max * (1.0 - (target as f64 / m as f64).powf(1.5)) * 0.65;
    let reach = 2.0 * r_max;
    let points: Vec<V3> = candidates.iter().map(|c| c.0).collect();
    let lists: Vec<Vec<(u32, f64)>> = neighbours(&points, reach)
        .into_par_iter()
        .map(|l| {
            l.into_iter()
                .map(|(j, d)| (j, (1.0 - d.max(r_min) / reach).powi(8)))
                .collect()
        })
        .collect();
    let mut weight: Vec<f64> = lists.iter().map(|l| l.iter().map(|x| x.1).sum()).collect();
    // Non-negative f64 order as their bits; ties go to the larger index.
    let mut heap: BinaryHeap<(u64, u32)> = weight
        .iter()
        .enumerate()
        .map(|(i, w)| (w.to_bits(), i as u32))
        .collect();
    let mut removed = vec![false; m];
    let mut alive = m;
    while alive > target {
        let Some((bits, i)) = heap.pop() else { break };
        let i = i as usize;
        if removed[i] || weight[i].to_bits() != bits {
            continue;
        }
        removed[i] = true;
        alive -= 1;
        for &(j, w) in &lists[i] {
            let j = j as usize;
            if !removed[j] {
                weight[j] = (weight[j] - w).max(0.0);
                heap.push((weight[j].to_bits(), j as u32));
            }
        }
    }
    (0..m).filter(|&i| !removed[i]).collect()
}

/// One relaxation sweep: each point pushed from its neighbours within
/// `RELAXATION_RADIUS * hex` in the plane of its triangle, then projected onto the mesh.
fn relax(points: &[(V3, u32)], bvh: &TriangleBvh, normals: &[V3], hex: f64, r: &Relaxation) -> Vec<(V3, u32)> {
    let radius = r.radius * hex;
    let positions: Vec<V3> = points.iter().map(|p| p.0).collect();
    let lists = neighbours(&positions, radius);
    points
        .par_iter()
        .zip(lists.par_iter())
        .map(|(&(p, t), list)| {
            let mut push = V3::zeros();
            for &(j, dist) in list {
                if dist > 0.0 {
                    let s = 1.0 - dist / radius;
                    push += (p - positions[j as usize]) * (s * s / dist);
                }
            }
            let n = normals[t as usize];
            push -= n * n.dot(&push);
            let mut step = push * (r.step * hex);
            let max = r.max_move * hex;
            if step.norm() > max {
                step *= max / step.norm();
            }
            match bvh.closest(&(p + step)) {
                Some(c) => (c.point, c.triangle),
                None => (p, t),
            }
        })
        .collect()
}

/// The points in order, each dropped when one kept before it is closer than `min_sep`.
fn thin(points: &[V3], min_sep: f64) -> Vec<V3> {
    let cell = |p: &V3| p.map(|c| (c / min_sep).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut kept: Vec<V3> = Vec::new();
    let s2 = min_sep * min_sep;
    for p in points {
        let c = cell(p);
        let mut clear = true;
        'search: for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(list) = grid.get(&[c.x + dx, c.y + dy, c.z + dz])
                        && list.iter().any(|&k| (kept[k] - p).norm_squared() < s2)
                    {
                        clear = false;
                        break 'search;
                    }
                }
            }
        }
        if clear {
            grid.entry([c.x, c.y, c.z]).or_default().push(kept.len());
            kept.push(*p);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::inside::tests::{cube_mesh, icosphere};
    use crate::{akinci_volumes, sample_sphere};
    use sph_core::CubicSpline;

    /// Nearest-neighbour distance of every point (brute force over a grid).
    fn nearest_distances(points: &[V3], reach: f64) -> Vec<f64> {
        neighbours(points, reach)
            .iter()
            .map(|l| l.iter().map(|x| x.1).fold(f64::INFINITY, f64::min))
            .collect()
    }

    struct Stats {
        within: f64,
        mean: f64,
        coverage: f64,
    }

    /// The fraction of particles whose nearest neighbour is within 15 % of `d`, the mean
    /// nearest-neighbour distance over `d`, and the largest distance over `d` from a random
    /// surface point to its nearest particle.
    fn stats(mesh: &TriangleMesh, points: &[V3], d: f64) -> Stats {
        let nn = nearest_distances(points, 3.0 * d);
        let within = nn.iter().filter(|&&x| (x - d).abs() <= 0.15 * d).count() as f64 / nn.len() as f64;
        let mean = nn.iter().sum::<f64>() / nn.len() as f64 / d;
        let tris: Vec<[V3; 3]> = mesh.triangles.iter().map(|t| corners(mesh, t)).collect();
        let areas: Vec<f64> = tris.iter().map(|t| 0.5 * double_area_vector(t).norm()).collect();
        let total = areas.iter().sum();
        let probes: Vec<V3> = random_surface_points(&tris, &areas, total, 50_000)
            .into_iter()
            .map(|p| p.0)
            .collect();
        let real = to_real(points.iter().copied());
        let mut grid = UniformGrid::default();
        grid.build(&real, (2.0 * d) as Real);
        let coverage = probes
            .par_iter()
            .map(|q| {
                let mut best = f64::INFINITY;
                grid.for_each_candidate(grid.raw_coords(&q.map(|c| c as Real)), |j| {
                    best = best.min((points[j as usize] - q).norm());
                });
                best
            })
            .reduce(|| 0.0, f64::max);
        Stats {
            within,
            mean,
            coverage: coverage / d,
        }
    }

    #[test]
    fn sphere_spacing_coverage_and_akinci_volume() {
        let d: Real = 0.05;
        let mesh = icosphere(5);
        let layers = sample_layers(&mesh, d, 1);
        assert_eq!(layers.len(), 1);
        let s = stats(&mesh, &layers[0], d as f64);
        let points = sample_mesh_surface(&mesh, d, 1).unwrap();
        let kernel = CubicSpline::for_particle_radius(d / 2.0);
        let v_mesh: f64 = akinci_volumes(&points, &kernel).iter().map(|&v| v as f64).sum();
        let analytic = sample_sphere(Vec3::zeros(), 1.0, d, 1);
        let v_sphere: f64 = akinci_volumes(&analytic, &kernel).iter().map(|&v| v as f64).sum();
        let ratio = v_mesh / v_sphere;
        println!(
            "sphere: {} particles (analytic {}), {:.2} % with nearest neighbour within 15 % of d, mean {:.3} d, coverage {:.3} d, volume ratio {ratio:.4}",
            points.len(),
            analytic.len(),
            100.0 * s.within,
            s.mean,
            s.coverage
        );
        assert!(s.within >= 0.95, "{}", s.within);
        assert!(s.coverage <= 0.75, "{}", s.coverage);
        assert!((ratio - 1.0).abs() <= 0.05, "{ratio}");
    }

    #[test]
    fn cube_spacing_and_coverage() {
        let d: Real = 0.05;
        let mesh = cube_mesh();
        let layers = sample_layers(&mesh, d, 1);
        let s = stats(&mesh, &layers[0], d as f64);
        println!(
            "cube: {} particles, {:.2} % with nearest neighbour within 15 % of d, mean {:.3} d, coverage {:.3} d",
            layers[0].len(),
            100.0 * s.within,
            s.mean,
            s.coverage
        );
        assert!(s.within >= 0.95, "{}", s.within);
        assert!(s.coverage <= 0.75, "{}", s.coverage);
    }

    #[test]
    fn inner_layers_of_a_sphere_lie_one_spacing_apart() {
        let d: Real = 0.05;
        let mesh = icosphere(4);
        let layers = sample_layers(&mesh, d, 3);
        assert_eq!(layers.len(), 3);
        let bvh = TriangleBvh::new(&mesh);
        for (k, layer) in layers.iter().enumerate() {
            let depth: Vec<f64> = layer
                .iter()
                .map(|p| bvh.closest(p).unwrap().dist2.sqrt() / d as f64)
                .collect();
            let (lo, hi) = depth
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
            println!(
                "sphere layer {k}: {} particles, depth {lo:.3} d to {hi:.3} d",
                layer.len()
            );
            assert!(
                lo >= k as f64 - 0.05 && hi <= k as f64 + 0.05,
                "layer {k}: {lo} .. {hi}"
            );
            // The shell of radius 1 - k d has (1 - k d)^2 of the area; at most a few percent
            // more particles were thinned out where the shell is denser.
            let expect = layers[0].len() as f64 * (1.0 - k as f64 * d as f64).powi(2);
            assert!(
                layer.len() as f64 >= 0.9 * expect && layer.len() <= layers[0].len(),
                "{k}: {}",
                layer.len()
            );
            let nn = nearest_distances(layer, 3.0 * d as f64);
            assert!(nn.iter().all(|&x| x >= INNER_MIN_SEPARATION * d as f64));
        }
    }

    #[test]
    fn inner_layers_of_a_thin_plate_stop_at_the_mid_surface() {
        // A plate 1.6 d thick: the first inner layer fits (0.6 d from the far side), the
        // second would cross the mid-surface and is clipped away entirely.
        let d: Real = 0.05;
        let t = 1.6 * d;
        let plate = cube_mesh().transformed(1.0, Vec3::zeros(), 0.0, Vec3::zeros());
        let plate = TriangleMesh {
            vertices: plate.vertices.iter().map(|v| Vec3::new(v.x, v.y, v.z * t)).collect(),
            triangles: plate.triangles,
        };
        let layers = sample_layers(&plate, d, 4);
        assert_eq!(layers.len(), 2, "{:?}", layers.iter().map(Vec::len).collect::<Vec<_>>());
        let bvh = TriangleBvh::new(&plate);
        let test = InsideTest::new(&plate);
        for p in &layers[1] {
            assert!(bvh.closest(p).unwrap().dist2.sqrt() >= 0.5 * d as f64 - 1e-9);
            assert!(test.winding_number_f64(p, f64::INFINITY) > 0.5);
            assert!(p.z > 0.0 && p.z < t as f64);
        }
        // The flattened output holds both layers.
        assert_eq!(
            sample_mesh_surface(&plate, d, 4).unwrap().len(),
            layers[0].len() + layers[1].len()
        );
    }

    #[test]
    fn open_mesh_gets_one_layer_and_empty_mesh_none() {
        let square = TriangleMesh {
            vertices: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        };
        let p = sample_mesh_surface(&square, 0.1, 3).unwrap();
        assert_eq!(p.len(), 108);
        assert!(
            p.iter()
                .all(|q| q.z == 0.0 && q.x >= 0.0 && q.x <= 1.0 && q.y >= 0.0 && q.y <= 1.0)
        );
        assert!(
            sample_mesh_surface(&TriangleMesh::default(), 0.1, 2)
                .unwrap()
                .is_empty()
        );
        for bad in [0.0, -0.1, Real::NAN] {
            let e = sample_mesh_surface(&TriangleMesh::default(), bad, 1)
                .unwrap_err()
                .to_string();
            assert!(e.contains("spacing_m"), "{e}");
        }
        let broken = TriangleMesh {
            vertices: vec![Vec3::zeros(); 3],
            triangles: vec![[0, 1, 3]],
        };
        let e = sample_mesh_surface(&broken, 0.1, 1).unwrap_err().to_string();
        assert!(e.contains("triangles[0]"), "{e}");
    }

    #[test]
    fn deterministic_and_independent_of_the_thread_count() {
        let mesh = icosphere(3);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let a = one.install(|| sample_mesh_surface(&mesh, 0.1, 2).unwrap());
        let b = two.install(|| sample_mesh_surface(&mesh, 0.1, 2).unwrap());
        assert_eq!(a.len(), b.len());
        assert!(
            a.iter()
                .zip(&b)
                .all(|(x, y)| x.iter().zip(y.iter()).all(|(u, v)| u.to_bits() == v.to_bits()))
        );
    }
}
