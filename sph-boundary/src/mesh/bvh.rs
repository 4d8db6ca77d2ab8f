//! A bounding-volume hierarchy over a mesh's triangles, in f64, for the two queries the mesh
//! code needs: the closest point on the surface (surface sampling, docs/methods.md section 3)
//! and the generalised winding number with the far-field dipole approximation of Barill et
//! al. 2018 ("Fast winding numbers for soups and clouds") over Jacobson et al. 2013.
//!
//! Built by median splits along the longest axis of the triangle centroids, so the tree and
//! every traversal are pure functions of the mesh: results never depend on the thread count.

use super::TriangleMesh;
use nalgebra::{Matrix3, Vector3};

/// A vector in f64: every geometric query runs in double precision whatever `Real` is.
pub(crate) type V3 = Vector3<f64>;

/// The most triangles in a leaf.
const LEAF_SIZE: usize = 8;

/// A node of the hierarchy. A leaf (`count > 0`) holds `slots[start..start + count]`; an
/// inner node's left child is the next node and its right child `right`.
#[derive(Clone, Debug)]
struct Node {
    lo: V3,
    hi: V3,
    /// The area-weighted centroid of the node's triangles (the expansion point).
    center: V3,
    /// The sum of the triangles' area-weighted normals `a_t n_t` (m^2): the dipole moment.
    dipole: V3,
    /// The second moment `sum_t a_t n_t (c_t - center)^T` (m^3), `c_t` the centroids.
    quadrupole: Matrix3<f64>,
    /// The largest distance from `center` to a vertex of the node's triangles (m).
    radius: f64,
    start: u32,
    count: u32,
    right: u32,
}

/// The closest point on the surface to a query point.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Closest {
    /// The squared distance (m^2).
    pub dist2: f64,
    /// The triangle's index in the mesh.
    pub triangle: u32,
    /// The closest point (m).
    pub point: V3,
}

/// The hierarchy with the triangles' corners copied in leaf order.
#[derive(Clone, Debug)]
pub(crate) struct TriangleBvh {
    nodes: Vec<Node>,
    /// Triangle corners in leaf order.
    corners: Vec<[V3; 3]>,
    /// The mesh index of each slot of `corners`.
    ids: Vec<u32>,
}

/// Twice the area vector `(b - a) x (c - a)`: the outward normal times twice the area for a
/// triangle wound counter-clockwise seen from outside.
#[inline]
pub(crate) fn double_area_vector(t: &[V3; 3]) -> V3 {
    (t[1] - t[0]).cross(&(t[2] - t[0]))
}

/// The corners of triangle `t` of `mesh` in f64.
#[inline]
pub(crate) fn corners(mesh: &TriangleMesh, t: &[u32; 3]) -> [V3; 3] {
    t.map(|i| mesh.vertices[i as usize].map(|c| c as f64))
}

/// The signed solid angle of triangle `t` seen from `q` (van Oosterom and Strackee 1983):
/// positive when `q` lies behind the triangle (on the side its normal points away from).
#[inline]
pub(crate) fn solid_angle(t: &[V3; 3], q: &V3) -> f64 {
    let a = t[0] - q;
    let b = t[1] - q;
    let c = t[2] - q;
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let num = a.dot(&b.cross(&c));
    let den = la * lb * lc + a.dot(&b) * lc + a.dot(&c) * lb + b.dot(&c) * la;
    2.0 * num.atan2(den)
}

/// The closest point to `p` on triangle `t` (Ericson, "Real-Time Collision Detection" 5.1.5).
pub(crate) fn closest_point_on_triangle(t: &[V3; 3], p: &V3) -> V3 {
    let (a, b, c) = (t[0], t[1], t[2]);
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return a + ab * v;
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return a + ac * w;
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return b + (c - b) * w;
    }
    let denom = va + vb + vc;
    if denom <= 0.0 {
        // A degenerate triangle: the nearest of its corners.
        return [a, b, c]
            .into_iter()
            .min_by(|x, y| (x - p).norm_squared().total_cmp(&(y - p).norm_squared()))
            .unwrap_or(a);
    }
    let v = vb / denom;
    let w = vc / denom;
    a + ab * v + ac * w
}

/// The squared distance from `p` to the box `[lo, hi]` (0 inside).
#[inline]
fn box_dist2(lo: &V3, hi: &V3, p: &V3) -> f64 {
    let mut s = 0.0;
    for k in 0..3 {
        let d = (lo[k] - p[k]).max(0.0).max(p[k] - hi[k]);
        s += d * d;
    }
    s
}

impl TriangleBvh {
    /// The hierarchy over every triangle of `mesh` (panics on a vertex index out of range).
    pub(crate) fn new(mesh: &TriangleMesh) -> Self {
        let all: Vec<[V3; 3]> = mesh.triangles.iter().map(|t| corners(mesh, t)).collect();
        let centroids: Vec<V3> = all.iter().map(|t| (t[0] + t[1] + t[2]) / 3.0).collect();
        let mut ids: Vec<u32> = (0..all.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * all.len() / LEAF_SIZE + 1);
        if !all.is_empty() {
            build(&mut nodes, &mut ids, 0, &all, &centroids);
        }
        let corners = ids.iter().map(|&i| all[i as usize]).collect();
        Self { nodes, corners, ids }
    }

    /// The bounding box of all triangles, or `None` for an empty mesh.
    pub(crate) fn bounds(&self) -> Option<(V3, V3)> {
        self.nodes.first().map(|n| (n.lo, n.hi))
    }

    /// The closest point on the mesh to `p`, or `None` for an empty mesh.
    pub(crate) fn closest(&self, p: &V3) -> Option<Closest> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best = Closest {
            dist2: f64::INFINITY,
            triangle: 0,
            point: *p,
        };
        let mut stack: Vec<(u32, f64)> = Vec::with_capacity(64);
        stack.push((0, box_dist2(&self.nodes[0].lo, &self.nodes[0].hi, p)));
        while let Some((n, bd)) = stack.pop() {
            if bd >= best.dist2 {
                continue;
            }
            let node = &self.nodes[n as usize];
            if node.count > 0 {
                let s = node.start as usize;
                for slot in s..s + node.count as usize {
                    let q = closest_point_on_triangle(&self.corners[slot], p);
                    let d2 = (q - p).norm_squared();
                    if d2 < best.dist2 {
                        best = Closest {
                            dist2: d2,
                            triangle: self.ids[slot],
                            point: q,
                        };
                    }
                }
            } else {
                let (l, r) = (n + 1, node.right);
                let dl = box_dist2(&self.nodes[l as usize].lo, &self.nodes[l as usize].hi, p);
                let dr = box_dist2(&self.nodes[r as usize].lo, &self.nodes[r as usize].hi, p);
                // The nearer child is searched first (pushed last).
                if dl <= dr {
                    stack.push((r, dr));
                    stack.push((l, dl));
                } else {
                    stack.push((l, dl));
                    stack.push((r, dr));
                }
            }
        }
        Some(best)
    }

    /// The generalised winding number at `q` (Jacobson et al. 2013): the sum of the signed
    /// solid angles of all triangles over 4 pi, with the clusters seen from farther than
    /// `beta` times their radius replaced by their far-field expansion to second order (the
    /// dipole and its first correction; Barill et al. 2018).
    /// `beta = f64::INFINITY` gives the exact sum. The sum runs in f64 in a fixed order.
    pub(crate) fn winding_number(&self, q: &V3, beta: f64) -> f64 {
        if self.nodes.is_empty() {
            return 0.0;
        }
        let beta2 = beta * beta;
        let mut sum = 0.0;
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            let r = node.center - q;
            let d2 = r.norm_squared();
            if d2 > beta2 * node.radius * node.radius {
                // The Taylor expansion of (x - q) / |x - q|^3 about the centre to first order
                // (the dipole and second-moment terms of Barill et al. 2018).
                let inv3 = 1.0 / (d2 * d2.sqrt());
                let m = &node.quadrupole;
                sum += inv3 * (r.dot(&node.dipole) + m.trace() - 3.0 * r.dot(&(m * r)) / d2);
                continue;
            }
            if node.count > 0 {
                let s = node.start as usize;
                for t in &self.corners[s..s + node.count as usize] {
                    sum += solid_angle(t, q);
                }
            } else {
                stack.push(node.right);
                stack.push(n + 1);
            }
        }
        sum / (4.0 * std::f64::consts::PI)
    }
}

/// Builds the subtree over `ids` (whose first slot is `offset`) and returns its node index.
fn build(nodes: &mut Vec<Node>, ids: &mut [u32], offset: usize, tris: &[[V3; 3]], centroids: &[V3]) -> u32 {
    let index = nodes.len() as u32;
    let mut lo = V3::repeat(f64::INFINITY);
    let mut hi = V3::repeat(f64::NEG_INFINITY);
    let mut clo = lo;
    let mut chi = hi;
    let mut dipole = V3::zeros();
    let mut weighted = V3::zeros();
    let mut area = 0.0;
    for &i in ids.iter() {
        let t = &tris[i as usize];
        for v in t {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        let c = &centroids[i as usize];
        clo = clo.inf(c);
        chi = chi.sup(c);
        let n2 = double_area_vector(t);
        let a = 0.5 * n2.norm();
        dipole += 0.5 * n2;
        weighted += a * c;
        area += a;
    }
    let center = if area > 0.0 { weighted / area } else { 0.5 * (lo + hi) };
    let radius = ids
        .iter()
        .flat_map(|&i| tris[i as usize].iter())
        .map(|v| (v - center).norm())
        .fold(0.0, f64::max);
    let mut quadrupole = Matrix3::zeros();
    for &i in ids.iter() {
        quadrupole += (0.5 * double_area_vector(&tris[i as usize])) * (centroids[i as usize] - center).transpose();
    }
    nodes.push(Node {
        lo,
        hi,
        center,
        dipole,
        quadrupole,
        radius,
        start: offset as u32,
        count: 0,
        right: 0,
    });
    if ids.len() <= LEAF_SIZE {
        nodes[index as usize].count = ids.len() as u32;
        return index;
    }
    let e = chi - clo;
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let mid = ids.len() / 2;
    ids.select_nth_unstable_by(mid, |&a, &b| {
        centroids[a as usize][axis]
            .total_cmp(&centroids[b as usize][axis])
            .then(a.cmp(&b))
    });
    let (left, right) = ids.split_at_mut(mid);
    build(nodes, left, offset, tris, centroids);
    let r = build(nodes, right, offset + mid, tris, centroids);
    nodes[index as usize].right = r;
    index
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> [V3; 3] {
        [V3::new(0.0, 0.0, 0.0), V3::new(1.0, 0.0, 0.0), V3::new(0.0, 1.0, 0.0)]
    }

    #[test]
    fn closest_point_regions() {
        let t = tri();
        let cases = [
            (V3::new(0.2, 0.2, 1.0), V3::new(0.2, 0.2, 0.0)),
            (V3::new(-1.0, -1.0, 0.0), V3::new(0.0, 0.0, 0.0)),
            (V3::new(2.0, -0.5, 0.3), V3::new(1.0, 0.0, 0.0)),
            (V3::new(0.5, -1.0, 0.0), V3::new(0.5, 0.0, 0.0)),
            (V3::new(1.0, 1.0, 0.0), V3::new(0.5, 0.5, 0.0)),
            (V3::new(-1.0, 0.5, 0.0), V3::new(0.0, 0.5, 0.0)),
        ];
        for (p, q) in cases {
            assert!((closest_point_on_triangle(&t, &p) - q).norm() < 1e-12, "{p:?}");
        }
    }

    /// The far-field expansion of a two-triangle cluster: its relative error falls as the
    /// inverse square of the distance (second order).
    #[test]
    fn far_field_expansion_is_second_order() {
        let v = [
            V3::new(0.0, 0.0, 0.0),
            V3::new(1.0, 0.0, 0.0),
            V3::new(0.0, 1.0, 0.3),
            V3::new(1.0, 1.0, 0.5),
        ];
        let mesh = TriangleMesh {
            vertices: v.iter().map(|v| v.map(|c| c as sph_core::Real)).collect(),
            triangles: vec![[0, 1, 2], [1, 3, 2]],
        };
        let bvh = TriangleBvh::new(&mesh);
        let rel = |dist: f64| {
            let q = V3::new(0.5, 0.3, 0.2) + V3::new(0.3, -0.5, 0.8).normalize() * dist;
            let exact = bvh.winding_number(&q, f64::INFINITY);
            (bvh.winding_number(&q, 0.0) - exact).abs() / exact.abs()
        };
        let (a, b, c) = (rel(4.0), rel(8.0), rel(16.0));
        assert!(a < 0.01 && a / b > 3.5 && b / c > 3.5, "{a} {b} {c}");
    }

    #[test]
    fn solid_angle_sign_and_size() {
        // Seen from straight below its corner at distance 0 (on the plane): 0.
        let t = tri();
        assert!(solid_angle(&t, &V3::new(5.0, 5.0, 0.0)).abs() < 1e-12);
        // The normal is +z: a point below sees a positive angle, above a negative one.
        let below = solid_angle(&t, &V3::new(0.2, 0.2, -0.01));
        let above = solid_angle(&t, &V3::new(0.2, 0.2, 0.01));
        assert!(below > 0.0 && above < 0.0);
        // Very close to the inside of the triangle the angle approaches 2 pi.
        let close = solid_angle(&t, &V3::new(0.2, 0.2, -1e-5));
        assert!((close - 2.0 * std::f64::consts::PI).abs() < 1e-3, "{close}");
    }
}
