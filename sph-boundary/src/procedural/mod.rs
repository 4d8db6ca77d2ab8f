//! Procedural solids for the MCVSPH paper's propeller and boat scenes (Ye et al., CGF 2024,
//! Section 5, Figs. 5, 9, 10 and 12).
//!
//! The paper shows a three-bladed propeller spinning about the vertical axis and a small boat
//! pushed by a propeller, but gives no geometry for either beyond the blades' radius of about
//! 0.5 m (from the authors' scene files). [`propeller_mesh`] and [`hull_mesh`] are plausible
//! choices, not the authors' shapes: every parameter is documented with its default, and the
//! shapes are deliberately simple (a cylinder hub with flat pitched blades; a hull whose
//! cross-section is scaled in plan view).
//!
//! Both produce a [`TriangleMesh`] made of closed, consistently outward-wound (counter-clockwise
//! seen from outside), watertight components: every undirected edge is used by exactly two
//! triangles, once in each direction. Components may intersect each other (a propeller's
//! blades run into its hub); the solid is their union, which is what a winding-number inside
//! test sees.

pub mod hull;
pub mod propeller;

pub use hull::{HullParams, hull_mesh};
pub use propeller::{PropellerParams, propeller_mesh};

use crate::mesh::TriangleMesh;
use sph_core::{Real, SimError, Vec3};

/// Accumulates vertices (computed in f64) and triangles of a [`TriangleMesh`].
#[derive(Debug, Default)]
struct MeshBuilder {
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
}

impl MeshBuilder {
    /// Adds one vertex and returns its index.
    fn vertex(&mut self, p: [f64; 3]) -> u32 {
        self.vertices.push(p);
        (self.vertices.len() - 1) as u32
    }

    /// Adds a ring of vertices and returns the index of its first one.
    fn ring(&mut self, points: &[[f64; 3]]) -> u32 {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(points);
        base
    }

    /// Joins two rings of `n` vertices starting at `a` and `b` by two triangles per quad. Both
    /// rings must run counter-clockwise about the direction from ring `a` to ring `b` for the
    /// triangles to face outward.
    fn join_rings(&mut self, a: u32, b: u32, n: u32) {
        for i in 0..n {
            let j = (i + 1) % n;
            self.triangles.push([a + i, a + j, b + j]);
            self.triangles.push([a + i, b + j, b + i]);
        }
    }

    /// Closes a ring of `n` vertices starting at `ring` by a fan about the vertex `center`.
    /// `facing_forward`: the cap faces the direction the ring runs counter-clockwise about
    /// (the end of a loft); otherwise the opposite one (its start).
    fn fan(&mut self, center: u32, ring: u32, n: u32, facing_forward: bool) {
        for i in 0..n {
            let j = (i + 1) % n;
            if facing_forward {
                self.triangles.push([center, ring + i, ring + j]);
            } else {
                self.triangles.push([center, ring + j, ring + i]);
            }
        }
    }

    /// Appends another builder's vertices and triangles (a separate component).
    fn append(&mut self, other: MeshBuilder) {
        let offset = self.vertices.len() as u32;
        self.vertices.extend(other.vertices);
        self.triangles.extend(
            other
                .triangles
                .into_iter()
                .map(|t| [t[0] + offset, t[1] + offset, t[2] + offset]),
        );
    }

    /// The mesh, vertices rounded to `Real`.
    fn build(self) -> TriangleMesh {
        TriangleMesh {
            vertices: self
                .vertices
                .into_iter()
                .map(|p| Vec3::new(p[0] as Real, p[1] as Real, p[2] as Real))
                .collect(),
            triangles: self.triangles,
        }
    }
}

/// Checks that `value` is a positive, finite length; the error names `{path}.{field}`.
fn positive_length(path: &str, field: &str, value: Real) -> Result<(), SimError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(SimError::invalid(
            format!("{path}.{field}"),
            value,
            "a positive, finite length in metres",
        ))
    }
}

/// Mesh checks shared by the tests of both shapes.
#[cfg(test)]
pub(crate) mod checks {
    use crate::mesh::TriangleMesh;
    use std::collections::HashMap;

    /// Vertex `i` in f64.
    pub fn v(mesh: &TriangleMesh, i: u32) -> [f64; 3] {
        let p = mesh.vertices[i as usize];
        [f64::from(p.x), f64::from(p.y), f64::from(p.z)]
    }

    fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }

    fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }

    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }

    /// Panics unless every directed edge occurs exactly once and its reverse exactly once
    /// (closed, watertight, consistently oriented), and every index is in range.
    pub fn assert_closed_and_oriented(mesh: &TriangleMesh) {
        let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
        for t in &mesh.triangles {
            for k in 0..3 {
                assert!((t[k] as usize) < mesh.vertices.len(), "index out of range in {t:?}");
                *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        for (&(a, b), &count) in &directed {
            assert_eq!(count, 1, "directed edge {a}->{b} used {count} times");
            assert_eq!(directed.get(&(b, a)), Some(&1), "edge {a}->{b} has no reverse");
        }
    }

    /// The smallest triangle area (m^2).
    pub fn min_triangle_area(mesh: &TriangleMesh) -> f64 {
        mesh.triangles
            .iter()
            .map(|t| {
                let (a, b, c) = (v(mesh, t[0]), v(mesh, t[1]), v(mesh, t[2]));
                let n = cross(sub(b, a), sub(c, a));
                0.5 * dot(n, n).sqrt()
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The signed volume by the divergence theorem (sum of det / 6), over the given triangles.
    pub fn signed_volume_of(mesh: &TriangleMesh, triangles: &[[u32; 3]]) -> f64 {
        triangles
            .iter()
            .map(|t| dot(v(mesh, t[0]), cross(v(mesh, t[1]), v(mesh, t[2]))) / 6.0)
            .sum()
    }

    /// The signed volume of the whole mesh (m^3).
    pub fn signed_volume(mesh: &TriangleMesh) -> f64 {
        signed_volume_of(mesh, &mesh.triangles)
    }

    /// The triangles grouped into edge-connected components.
    pub fn components(mesh: &TriangleMesh) -> Vec<Vec<[u32; 3]>> {
        let n = mesh.vertices.len();
        let mut parent: Vec<usize> = (0..n).collect();
        fn find(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        for t in &mesh.triangles {
            for k in 1..3 {
                let (a, b) = (find(&mut parent, t[0] as usize), find(&mut parent, t[k] as usize));
                parent[a] = b;
            }
        }
        let mut groups: HashMap<usize, Vec<[u32; 3]>> = HashMap::new();
        for t in &mesh.triangles {
            let root = find(&mut parent, t[0] as usize);
            groups.entry(root).or_default().push(*t);
        }
        let mut out: Vec<_> = groups.into_values().collect();
        out.sort_by_key(|g| g[0]);
        out
    }

    /// The distances along the ray `origin + s dir` (s in any sign) at which it crosses the
    /// given triangles (Moller-Trumbore), sorted.
    pub fn ray_hits(mesh: &TriangleMesh, triangles: &[[u32; 3]], origin: [f64; 3], dir: [f64; 3]) -> Vec<f64> {
        let mut hits = Vec::new();
        for t in triangles {
            let (a, b, c) = (v(mesh, t[0]), v(mesh, t[1]), v(mesh, t[2]));
            let (e1, e2) = (sub(b, a), sub(c, a));
            let p = cross(dir, e2);
            let det = dot(e1, p);
            if det.abs() < 1e-14 {
                continue;
            }
            let s = sub(origin, a);
            let u = dot(s, p) / det;
            let q = cross(s, e1);
            let w = dot(dir, q) / det;
            if (0.0..=1.0).contains(&u) && w >= 0.0 && u + w <= 1.0 {
                hits.push(dot(e2, q) / det);
            }
        }
        hits.sort_by(f64::total_cmp);
        hits
    }

    /// The axis-aligned bounds of the vertices: (min, max).
    pub fn bounds(mesh: &TriangleMesh) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for i in 0..mesh.vertices.len() as u32 {
            let p = v(mesh, i);
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }
}
