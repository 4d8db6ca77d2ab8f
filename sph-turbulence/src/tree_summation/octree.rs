//! The octree of the tree code: built deterministically over the real vortex particles (the
//! padding of [`VortexParticles`] is left out), nodes in depth-first order in one flat
//! `Vec` with a skip index (the node after the subtree), so that a traversal needs no stack,
//! and the vortices re-sorted so that each node's are one contiguous range.
//!
//! A node is split at the centre of the tight bounding box of its vortices, along the axes
//! whose extent is at least half the largest one (so that long thin sets, such as a vortex
//! tube, give near-cubic cells rather than needles): two to eight children. A node is a leaf
//! when it holds at most `leaf_size` vortices, when all of them are at one point, or at depth
//! [`MAX_DEPTH`]. The midpoint is taken in f64, strictly between two distinct f32
//! coordinates, so every split separates at least two children.
//!
//! Every buffer is kept between builds and cleared, not freed: the node buffer is reserved
//! for `2 n - 1` nodes (an upper bound: leaves hold at least one vortex and every inner
//! node has at least two children), so no allocation happens for a set of the same or
//! smaller size after the first build.

use super::expansion::Moments;
use crate::biot_savart::{VortexArrays, VortexParticles};
use sph_core::Real;

/// The deepest level; a node there is a leaf whatever its count.
pub(crate) const MAX_DEPTH: usize = 48;

/// One node of the octree.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Node {
    /// The expansion centre `c` (m): the centre of the tight bounding box.
    pub centre: [Real; 3],
    /// `(b / theta)^2` (m^2), `b` the tight bounding box's diagonal: the node's expansion is
    /// used at targets with `|t - c|^2` above it.
    pub open2: Real,
    /// The node's vortices are `lo..hi` of the sorted arrays.
    pub lo: u32,
    /// See `lo`.
    pub hi: u32,
    /// The index of the first node after this node's subtree.
    pub skip: u32,
    /// Whether the node has no children.
    pub leaf: bool,
    /// The moments about `centre`.
    pub moments: Moments,
}

/// The octree and the vortices sorted into its order.
#[derive(Clone, Debug, Default)]
pub(crate) struct Octree {
    /// The nodes, depth-first (the root first, a node's children right after it).
    pub nodes: Vec<Node>,
    x: Vec<Real>,
    y: Vec<Real>,
    z: Vec<Real>,
    sx: Vec<Real>,
    sy: Vec<Real>,
    sz: Vec<Real>,
    order: Vec<u32>,
    scratch: Vec<u32>,
}

/// The state of one build.
struct Builder<'a> {
    v: VortexArrays<'a>,
    order: &'a mut [u32],
    scratch: &'a mut [u32],
    nodes: &'a mut Vec<Node>,
    leaf_size: usize,
    inv_theta2: f64,
}

impl Octree {
    /// Rebuilds the tree over `vortices` (their first `len()` entries), with at most
    /// `leaf_size` vortices per leaf (but see the module's notes) and the acceptance
    /// distances of opening angle `opening_angle`.
    pub fn build(&mut self, vortices: &VortexParticles, leaf_size: usize, opening_angle: Real) {
        let n = vortices.len();
        let v = vortices.arrays();
        self.nodes.clear();
        self.nodes.reserve((2 * n).saturating_sub(1));
        self.order.clear();
        self.order.extend(0..n as u32);
        self.scratch.clear();
        self.scratch.resize(n, 0);
        if n > 0 {
            let theta = opening_angle as f64;
            let mut builder = Builder {
                v,
                order: &mut self.order,
                scratch: &mut self.scratch,
                nodes: &mut self.nodes,
                leaf_size,
                inv_theta2: 1.0 / (theta * theta),
            };
            builder.node(0, n, 0);
        }
        for (sorted, source) in [
            (&mut self.x, v.x),
            (&mut self.y, v.y),
            (&mut self.z, v.z),
            (&mut self.sx, v.sx),
            (&mut self.sy, v.sy),
            (&mut self.sz, v.sz),
        ] {
            sorted.clear();
            sorted.extend(self.order.iter().map(|&k| source[k as usize]));
        }
    }

    /// The vortices in tree order.
    pub fn sorted(&self) -> VortexArrays<'_> {
        VortexArrays {
            x: &self.x,
            y: &self.y,
            z: &self.z,
            sx: &self.sx,
            sy: &self.sy,
            sz: &self.sz,
        }
    }
}

impl Builder<'_> {
    /// The position of vortex `k` in f64.
    #[inline(always)]
    fn position(&self, k: u32) -> [f64; 3] {
        let k = k as usize;
        [self.v.x[k] as f64, self.v.y[k] as f64, self.v.z[k] as f64]
    }

    /// Builds the subtree of the vortices `order[lo..hi]` at `depth`, appending its nodes.
    fn node(&mut self, lo: usize, hi: usize, depth: usize) {
        let mut min = [f64::INFINITY; 3];
        let mut max = [f64::NEG_INFINITY; 3];
        for &k in &self.order[lo..hi] {
            let p = self.position(k);
            for a in 0..3 {
                min[a] = min[a].min(p[a]);
                max[a] = max[a].max(p[a]);
            }
        }
        let centre = [0, 1, 2].map(|a| 0.5 * (min[a] + max[a]));
        let extent = [0, 1, 2].map(|a| max[a] - min[a]);
        let diagonal2 = extent.iter().map(|e| e * e).sum::<f64>();
        let v = self.v;
        let moments = Moments::about(
            centre,
            self.order[lo..hi].iter().map(|&k| {
                let k = k as usize;
                ([v.x[k], v.y[k], v.z[k]], [v.sx[k], v.sy[k], v.sz[k]])
            }),
        );
        let largest = extent.iter().copied().fold(0.0, f64::max);
        let leaf = hi - lo <= self.leaf_size || largest == 0.0 || depth >= MAX_DEPTH;
        let index = self.nodes.len();
        self.nodes.push(Node {
            centre: centre.map(|c| c as Real),
            open2: (diagonal2 * self.inv_theta2) as Real,
            lo: lo as u32,
            hi: hi as u32,
            skip: 0,
            leaf,
            moments,
        });
        if !leaf {
            let split = [0, 1, 2].map(|a| extent[a] > 0.0 && extent[a] >= 0.5 * largest);
            let octant =
                |p: [f64; 3]| -> usize { (0..3).map(|a| usize::from(split[a] && p[a] > centre[a]) << a).sum() };
            // A stable counting sort of the range by octant.
            let mut count = [0usize; 8];
            for &k in &self.order[lo..hi] {
                count[octant(self.position(k))] += 1;
            }
            let mut start = [0usize; 8];
            let mut next = lo;
            for c in 0..8 {
                start[c] = next;
                next += count[c];
            }
            let mut cursor = start;
            for p in lo..hi {
                let k = self.order[p];
                let c = octant(self.position(k));
                self.scratch[cursor[c]] = k;
                cursor[c] += 1;
            }
            self.order[lo..hi].copy_from_slice(&self.scratch[lo..hi]);
            for c in 0..8 {
                if count[c] > 0 {
                    self.node(start[c], start[c] + count[c], depth + 1);
                }
            }
        }
        self.nodes[index].skip = self.nodes.len() as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::Vec3;

    fn ring(n: usize, radius: Real) -> VortexParticles {
        let mut v = VortexParticles::new();
        for k in 0..n {
            let a = k as Real / n as Real * std::f64::consts::TAU as Real;
            v.push(
                Vec3::new(radius * a.cos(), radius * a.sin(), 0.0),
                Vec3::new(-a.sin(), a.cos(), 0.0),
            );
        }
        v
    }

    /// Leaves partition the vortices, every node's range is the union of its children's,
    /// and the monopoles add up.
    #[test]
    fn the_tree_partitions_the_vortices() {
        let v = ring(1000, 1.0);
        let mut tree = Octree::default();
        tree.build(&v, 16, 0.5);
        let nodes = &tree.nodes;
        assert_eq!(
            (nodes[0].lo, nodes[0].hi, nodes[0].skip as usize),
            (0, 1000, nodes.len())
        );
        let mut covered = 0;
        for (i, n) in nodes.iter().enumerate() {
            if n.leaf {
                assert_eq!(n.skip as usize, i + 1);
                assert!(n.hi - n.lo <= 16);
                assert_eq!(n.lo, covered);
                covered = n.hi;
            } else {
                let mut c = i + 1;
                let mut lo = n.lo;
                let mut s = [0.0f64; 3];
                while c < n.skip as usize {
                    assert_eq!(nodes[c].lo, lo);
                    lo = nodes[c].hi;
                    for a in 0..3 {
                        s[a] += nodes[c].moments.s[a] as f64;
                    }
                    c = nodes[c].skip as usize;
                }
                assert_eq!(lo, n.hi);
                for a in 0..3 {
                    assert!((s[a] - n.moments.s[a] as f64).abs() < 1e-4);
                }
            }
        }
        assert_eq!(covered, 1000);
        let mut sorted: Vec<u32> = tree.order.clone();
        sorted.sort_unstable();
        assert!(sorted.iter().copied().eq(0..1000));
    }

    #[test]
    fn coincident_vortices_make_one_leaf() {
        let mut v = VortexParticles::new();
        for _ in 0..100 {
            v.push(Vec3::new(0.5, 0.5, 0.5), Vec3::new(1.0, 0.0, 0.0));
        }
        let mut tree = Octree::default();
        tree.build(&v, 16, 0.5);
        assert_eq!(tree.nodes.len(), 1);
        assert!(tree.nodes[0].leaf);
        assert_eq!(tree.nodes[0].open2, 0.0);
    }

    /// After the first build, rebuilding for the same or a smaller set reuses every buffer.
    #[test]
    fn rebuilding_reuses_the_buffers() {
        let mut tree = Octree::default();
        tree.build(&ring(2000, 1.0), 16, 0.5);
        let pointers = (
            tree.nodes.as_ptr(),
            tree.x.as_ptr(),
            tree.order.as_ptr(),
            tree.scratch.as_ptr(),
        );
        for n in [2000, 1500, 17, 0, 2000] {
            tree.build(&ring(n, 0.3), 8, 0.7);
            assert_eq!(
                pointers,
                (
                    tree.nodes.as_ptr(),
                    tree.x.as_ptr(),
                    tree.order.as_ptr(),
                    tree.scratch.as_ptr()
                ),
                "{n} vortices"
            );
        }
    }
}
