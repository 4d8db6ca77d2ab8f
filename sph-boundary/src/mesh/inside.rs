//! Inside or outside a mesh, robustly, by the generalised winding number (Jacobson, Kavan and
//! Sorkine-Hornung 2013, "Robust inside-outside segmentation using generalized winding
//! numbers"): `w(q) = sum_t Omega_t(q) / (4 pi)`, the signed solid angles `Omega_t` of the
//! triangles seen from `q` (van Oosterom and Strackee 1983). For a closed, outward-wound mesh
//! `w` is 1 inside and 0 outside; for a mesh with small holes (the scanned dragon) it stays
//! close to those values away from the holes, and `q` is inside where `w > 1/2`.
//!
//! Clusters of triangles seen from farther than [`FAR_FIELD_BETA`] times their radius count
//! by their far-field expansion, the dipole `(p_c - q) . sum_t a_t n_t / |p_c - q|^3` and its
//! second-order correction (Barill et al. 2018, "Fast winding numbers for soups and
//! clouds"), over a median-split bounding-volume hierarchy. Each point's sum runs in f64 in a fixed order, so the results do not depend on
//! the thread count. Points outside the mesh's bounding box (grown by a small margin) are
//! outside without any sum. Used to carve initial fluid out of solids and to clip the inner
//! particle layers of [`crate::mesh::sample_mesh_surface`] (docs/methods.md section 3).

use super::TriangleMesh;
use super::bvh::{TriangleBvh, V3};
use rayon::prelude::*;
use sph_core::{Real, Vec3};

/// A cluster of triangles counts by its far-field expansion when the query point is farther
/// from its centre than this many times its radius. At 4 the winding numbers of random points
/// in the bunny's and dragon's boxes stay within 1e-2 of the exact sum (4.4e-3 measured on
/// the bunny, 2.4e-3 on the dragon), and 100 000 points take about 0.9 s against the 10 000-triangle dragon on
/// 2 cores (the exact sum: about 22 s).
pub const FAR_FIELD_BETA: f64 = 4.0;

/// The margin of the bounding-box early out, relative to the box's diagonal.
const BOX_MARGIN: f64 = 1e-6;

/// A mesh prepared for many inside tests: its triangle hierarchy with the clusters' dipoles,
/// and its bounding box. Build once per mesh (milliseconds for 10 000 triangles), query as
/// often as needed.
#[derive(Clone, Debug)]
pub struct InsideTest {
    bvh: TriangleBvh,
    lo: V3,
    hi: V3,
}

impl InsideTest {
    /// Prepares `mesh` (panics on a vertex index out of range).
    pub fn new(mesh: &TriangleMesh) -> Self {
        let bvh = TriangleBvh::new(mesh);
        let (lo, hi) = match bvh.bounds() {
            Some((lo, hi)) => {
                let m = BOX_MARGIN * (hi - lo).norm() + 1e-12;
                (lo - V3::repeat(m), hi + V3::repeat(m))
            }
            // Empty: a box nothing is in.
            None => (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY)),
        };
        Self { bvh, lo, hi }
    }

    /// The winding number at `p` in f64 with far-field parameter `beta` (`f64::INFINITY`:
    /// the exact sum over every triangle): 0 outside the grown bounding box, NaN for a
    /// non-finite point.
    pub(crate) fn winding_number_f64(&self, p: &V3, beta: f64) -> f64 {
        if !p.iter().all(|c| c.is_finite()) {
            return f64::NAN;
        }
        if (0..3).any(|k| p[k] < self.lo[k] || p[k] > self.hi[k]) {
            return 0.0;
        }
        self.bvh.winding_number(p, beta)
    }

    /// The generalised winding number at `p` (Jacobson et al. 2013): about 1 inside, 0
    /// outside, exactly 0 outside the mesh's bounding box, NaN for a non-finite point.
    pub fn winding_number(&self, p: &Vec3) -> Real {
        self.winding_number_f64(&p.map(|c| c as f64), FAR_FIELD_BETA) as Real
    }

    /// Whether `p` is inside the mesh: winding number above 1/2 (never for a non-finite point).
    pub fn contains(&self, p: &Vec3) -> bool {
        self.winding_number_f64(&p.map(|c| c as f64), FAR_FIELD_BETA) > 0.5
    }

    /// [`InsideTest::winding_number`] of every point, in parallel over the points.
    pub fn winding_numbers(&self, points: &[Vec3]) -> Vec<Real> {
        points.par_iter().map(|p| self.winding_number(p)).collect()
    }

    /// [`InsideTest::contains`] of every point, in parallel over the points.
    pub fn inside(&self, points: &[Vec3]) -> Vec<bool> {
        points.par_iter().map(|p| self.contains(p)).collect()
    }
}

/// The generalised winding number (Jacobson et al. 2013) of `mesh` at every point: about 1
/// inside, 0 outside, exactly 0 outside the mesh's bounding box, NaN for a non-finite point.
/// Parallel over the points; the result does not depend on the thread count. For repeated
/// queries on one mesh, build an [`InsideTest`] once.
pub fn winding_numbers(mesh: &TriangleMesh, points: &[Vec3]) -> Vec<Real> {
    InsideTest::new(mesh).winding_numbers(points)
}

/// Whether each point is inside `mesh`: generalised winding number (Jacobson et al. 2013)
/// above 1/2. Robust to small holes and self-intersections; parallel over the points, the
/// result independent of the thread count.
pub fn inside(mesh: &TriangleMesh, points: &[Vec3]) -> Vec<bool> {
    InsideTest::new(mesh).inside(points)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::mesh::bvh::corners;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    /// The unit cube `[0, 1]^3` as 12 outward-wound triangles.
    pub(crate) fn cube_mesh() -> TriangleMesh {
        let vertices = (0..8)
            .map(|i| Vec3::new((i & 1) as Real, ((i >> 1) & 1) as Real, ((i >> 2) & 1) as Real))
            .collect();
        let triangles = vec![
            [0, 2, 3],
            [0, 3, 1], // z = 0, normal -z
            [4, 5, 7],
            [4, 7, 6], // z = 1, +z
            [0, 1, 5],
            [0, 5, 4], // y = 0, -y
            [2, 6, 7],
            [2, 7, 3], // y = 1, +y
            [0, 4, 6],
            [0, 6, 2], // x = 0, -x
            [1, 3, 7],
            [1, 7, 5], // x = 1, +x
        ];
        TriangleMesh { vertices, triangles }
    }

    /// A unit icosphere centred at the origin, `levels` times subdivided (20 * 4^levels
    /// outward-wound triangles, vertices on the sphere).
    pub(crate) fn icosphere(levels: usize) -> TriangleMesh {
        let t = (1.0 + 5.0f64.sqrt()) / 2.0;
        let mut v: Vec<V3> = [
            [-1.0, t, 0.0],
            [1.0, t, 0.0],
            [-1.0, -t, 0.0],
            [1.0, -t, 0.0],
            [0.0, -1.0, t],
            [0.0, 1.0, t],
            [0.0, -1.0, -t],
            [0.0, 1.0, -t],
            [t, 0.0, -1.0],
            [t, 0.0, 1.0],
            [-t, 0.0, -1.0],
            [-t, 0.0, 1.0],
        ]
        .iter()
        .map(|c| V3::new(c[0], c[1], c[2]).normalize())
        .collect();
        let mut f: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..levels {
            let mut mid = std::collections::HashMap::new();
            let mut midpoint = |a: u32, b: u32, v: &mut Vec<V3>| {
                *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    v.push(((v[a as usize] + v[b as usize]) / 2.0).normalize());
                    v.len() as u32 - 1
                })
            };
            let mut next = Vec::with_capacity(4 * f.len());
            for &[a, b, c] in &f {
                let ab = midpoint(a, b, &mut v);
                let bc = midpoint(b, c, &mut v);
                let ca = midpoint(c, a, &mut v);
                next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            f = next;
        }
        TriangleMesh {
            vertices: v.iter().map(|p| p.map(|c| c as Real)).collect(),
            triangles: f,
        }
    }

    pub(crate) fn shipped(name: &str) -> TriangleMesh {
        let path = format!("{}/../sph-scenes/assets/meshes/{name}.obj", env!("CARGO_MANIFEST_DIR"));
        TriangleMesh::from_obj_file(path).unwrap()
    }

    /// The number of crossings of the ray `p + s dir`, s > 0, with the mesh (Moller and
    /// Trumbore 1997).
    fn ray_crossings(tris: &[[V3; 3]], p: &V3, dir: &V3) -> usize {
        tris.iter()
            .filter(|t| {
                let e1 = t[1] - t[0];
                let e2 = t[2] - t[0];
                let h = dir.cross(&e2);
                let a = e1.dot(&h);
                if a.abs() < 1e-14 {
                    return false;
                }
                let s = p - t[0];
                let u = s.dot(&h) / a;
                if !(0.0..=1.0).contains(&u) {
                    return false;
                }
                let q = s.cross(&e1);
                let v = dir.dot(&q) / a;
                if v < 0.0 || u + v > 1.0 {
                    return false;
                }
                e2.dot(&q) / a > 0.0
            })
            .count()
    }

    /// Inside by the parity of ray crossings, majority vote over `dirs`.
    fn ray_parity_inside(tris: &[[V3; 3]], p: &V3, dirs: &[V3]) -> bool {
        let odd = dirs.iter().filter(|d| ray_crossings(tris, p, d) % 2 == 1).count();
        2 * odd > dirs.len()
    }

    fn random_points_in_box(mesh: &TriangleMesh, n: usize, seed: u64) -> Vec<Vec3> {
        let b = mesh.bounds().unwrap();
        let (lo, e) = (b.min.map(|c| c as f64), b.extent().map(|c| c as f64));
        let mut rng = Pcg64::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let u = V3::new(rng.random(), rng.random(), rng.random());
                (lo + e.component_mul(&u)).map(|c| c as Real)
            })
            .collect()
    }

    /// Agreement of the winding-number test with ray parity on random points in the box;
    /// returns the agreement rate and the largest distance to the surface of a disagreement.
    fn agreement(mesh: &TriangleMesh, n: usize) -> (f64, f64, usize) {
        let tris: Vec<[V3; 3]> = mesh.triangles.iter().map(|t| corners(mesh, t)).collect();
        let mut rng = Pcg64::seed_from_u64(77);
        let dirs: Vec<V3> = (0..5)
            .map(|_| {
                V3::new(
                    rng.random::<f64>() - 0.5,
                    rng.random::<f64>() - 0.5,
                    rng.random::<f64>() - 0.5,
                )
                .normalize()
            })
            .collect();
        let points = random_points_in_box(mesh, n, 5);
        let wn = inside(mesh, &points);
        let bvh = TriangleBvh::new(mesh);
        let mut agree = 0;
        let mut worst: f64 = 0.0;
        let mut disagreements = 0;
        for (p, &w) in points.iter().zip(&wn) {
            let q = p.map(|c| c as f64);
            if ray_parity_inside(&tris, &q, &dirs) == w {
                agree += 1;
            } else {
                disagreements += 1;
                worst = worst.max(bvh.closest(&q).unwrap().dist2.sqrt());
            }
        }
        (agree as f64 / n as f64, worst, disagreements)
    }

    #[test]
    fn cube_and_sphere_exact_far_from_the_surface() {
        let cube = cube_mesh();
        let pts = [
            Vec3::new(0.5, 0.5, 0.5),
            Vec3::new(0.1, 0.9, 0.1),
            Vec3::new(0.95, 0.05, 0.5),
            Vec3::new(1.5, 0.5, 0.5),
            Vec3::new(0.5, -0.1, 0.5),
            Vec3::new(1.05, 1.05, 1.05),
            Vec3::new(-3.0, 0.5, 0.5),
        ];
        let w = winding_numbers(&cube, &pts);
        let expect = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        for ((p, w), e) in pts.iter().zip(&w).zip(expect) {
            assert!((w - e).abs() < 1e-4, "{p:?}: {w}");
        }
        assert_eq!(inside(&cube, &pts), [true, true, true, false, false, false, false]);
        let sphere = icosphere(3);
        let mut rng = Pcg64::seed_from_u64(3);
        let pts: Vec<Vec3> = (0..2000)
            .map(|_| {
                Vec3::new(
                    rng.random::<Real>() - 0.5,
                    rng.random::<Real>() - 0.5,
                    rng.random::<Real>() - 0.5,
                ) * 3.0
            })
            .filter(|p| (p.norm() - 1.0).abs() > 0.05)
            .collect();
        let w = winding_numbers(&sphere, &pts);
        for (p, w) in pts.iter().zip(&w) {
            let e = if p.norm() < 1.0 { 1.0 } else { 0.0 };
            // Deep inside a sphere the far-field errors of all clusters add up (the worst case).
            assert!((w - e).abs() < 0.03, "{p:?}: {w}");
        }
        // Non-finite points are never inside.
        let nan = Vec3::new(Real::NAN, 0.5, 0.5);
        assert!(winding_numbers(&cube, &[nan])[0].is_nan());
        assert_eq!(inside(&cube, &[nan]), [false]);
        // An empty mesh has nothing inside.
        assert_eq!(inside(&TriangleMesh::default(), &pts[..3]), [false; 3]);
    }

    #[test]
    fn far_field_matches_the_exact_sum() {
        for name in ["bunny", "dragon"] {
            let mesh = shipped(name);
            let test = InsideTest::new(&mesh);
            let pts = random_points_in_box(&mesh, 400, 11);
            let mut worst: f64 = 0.0;
            for p in &pts {
                let q = p.map(|c| c as f64);
                let exact = test.winding_number_f64(&q, f64::INFINITY);
                let fast = test.winding_number_f64(&q, FAR_FIELD_BETA);
                worst = worst.max((exact - fast).abs());
            }
            println!("{name}: largest |fast - exact| winding number {worst:.2e}");
            assert!(worst < 1e-2, "{name}: {worst}");
        }
    }

    #[test]
    fn bunny_agrees_with_ray_parity() {
        let mesh = shipped("bunny");
        let (rate, worst, n) = agreement(&mesh, 4000);
        println!(
            "bunny: agreement {:.4} %, {n} disagreements, farthest {worst:.2e} m from the surface",
            100.0 * rate
        );
        assert!(rate >= 0.995, "{rate}");
        assert!(worst < 5e-3, "{worst}");
    }

    #[test]
    fn dragon_agrees_with_ray_parity() {
        let mesh = shipped("dragon");
        let (rate, worst, n) = agreement(&mesh, 4000);
        println!(
            "dragon: agreement {:.4} %, {n} disagreements, farthest {worst:.2e} m from the surface",
            100.0 * rate
        );
        assert!(rate >= 0.98, "{rate}");
    }

    #[test]
    fn independent_of_the_thread_count() {
        let mesh = shipped("dragon");
        let pts = random_points_in_box(&mesh, 3000, 21);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let a = one.install(|| winding_numbers(&mesh, &pts));
        let b = two.install(|| winding_numbers(&mesh, &pts));
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}
