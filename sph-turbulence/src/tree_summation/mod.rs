//! A Barnes-Hut tree code for the regularised Biot-Savart sum (Barnes and Hut 1986, Nature
//! 324, 446; for the regularised kernel, Lindsay and Krasny 2001, J. Comput. Phys. 172, 879):
//! [`BarnesHutSummation`], behind the same [`BiotSavartSummation`] trait as the exact
//! [`DirectSummation`](crate::DirectSummation).
//!
//! Three parts: the octree over the vortices (`octree`), the kernel and its far-field
//! expansion (`expansion`), and the traversal per group of targets (here).

mod expansion;
mod octree;

pub(crate) use expansion::{GROUP, Lanes, near_field_group};

use crate::biot_savart::{BiotSavartSummation, VortexParticles};
use expansion::{Fused, MulAdd, Separate, far_field_group};
use octree::Octree;
use rayon::prelude::*;
use sph_core::real::PI;
use sph_core::{Avx2, Avx512, Real, SimError, Vec3};

/// Target groups per parallel work item.
const GROUPS_PER_TASK: usize = 8;

/// A Barnes-Hut tree code for the regularised Biot-Savart sum of
/// [`BiotSavartSummation`] (Barnes and Hut 1986, Nature 324; Lindsay and Krasny 2001,
/// J. Comput. Phys. 172, whose tree code is for this kernel):
///
/// `u(t) = (1 / 4 pi) sum_k s_k x K(t - x_k)`, `K(r) = r / (|r|^2 + eps^2)^(3/2)`.
///
/// - **Tree**: an octree over the vortex particles, rebuilt (deterministically) at every
///   call, at most `leaf_size` vortices per leaf; buffers are kept, so that no allocation
///   happens after the first call for a set of the same or smaller size.
/// - **Expansion** of a node with vortices `x_k`, strengths `s_k`, about the centre `c` of the
///   tight bounding box of its vortices, at `d = t - c`, `q = |d|^2 + eps^2`: with the
///   monopole `S = sum s_k`, the dipole `D = sum s_k (x_k - c)^T` (3x3) and the quadrupole
///   `Q_mjl = sum (s_k)_m (x_k - c)_j (x_k - c)_l`,
///
///   `sum_k s_k x K(t - x_k) ~ S x d / q^(3/2) - a(D) / q^(3/2) + 3 (D d) x d / q^(5/2) + quadrupole`,
///
///   the Taylor series of `K(d - (x_k - c))` with the Jacobian
///   `J_K(d) = I / q^(3/2) - 3 d d^T / q^(5/2)`; `a(D)_i = eps_ijk D_jk`; the quadrupole term
///   is `g1 a(M) + (g1 / 2) T x d + (g2 / 2) (M d) x d` with `M_mn = sum_l Q_mnl d_l`,
///   `T_m = sum_j Q_mjj`, `g1 = -3 / q^(5/2)`, `g2 = 15 / q^(7/2)`. The dipole is needed:
///   closed vortex systems (rings, the vorticity loss of a flow) have near-zero `S`.
/// - **Acceptance** (the multipole acceptance criterion): a node's expansion is used at a
///   target when `b < theta |t - c|`, `b` the diagonal of the node's bounding box and
///   `theta` the opening angle (dimensionless); otherwise its children are visited, and a
///   leaf is summed exactly, with the kernel of `DirectSummation` (a vortex at exactly the
///   target contributes nothing). The box centre bounds `|x_k - c| <= b / 2`, so the
///   expansion's ratio `|x_k - c| / |t - c|` stays below `theta / 2`, and with `theta <= 1`
///   a target inside a node's box never uses the node's expansion.
/// - **Groups of targets**: the targets are sorted along a Morton curve and taken eight at a
///   time (one SIMD lane each); a group walks the tree once, and `|t - c|` in the criterion is
///   the distance from `c` to the group's bounding box, so the criterion holds for each
///   target of the group. A target's result therefore depends on the targets it is grouped
///   with (its interaction list is its group's, a refinement of its own: every node it would
///   open is opened), but not
///   on the thread count: groups are formed from the target set alone, each group's walk is
///   sequential in the tree's fixed order, and groups run in parallel chunks with rayon.
///   The result is bit-identical for any thread count.
/// - **Defaults**, measured against `DirectSummation` in f32 (`tests/fast_biot_savart.rs`):
///   `theta = 0.7`, 32 vortices per leaf, with the quadrupole. Random zero-mean strengths
///   uniform in a cube are the hardest set (the field is a sum of cancelling terms): there the
///   relative RMS error is 2e-3 to 5e-3 at 600 to 60 000 vortices, up to 1.3e-2 at
///   `theta = 1`, and without the quadrupole 0.8e-2 to 2e-2 at `theta = 0.7`. At equal error the
///   quadrupole is the faster (60 000 x 60 000: 3.7e-3 in 0.31 s with it at `theta = 0.7`,
///   6.9e-3 in 0.34 s without at `theta = 0.5`). Clustered blobs, a Lamb-Oseen tube and a
///   thin ring are several times more accurate. Single-precision accumulation is enough (`theta -> 0`
///   gives the direct sum to 1e-6).
#[derive(Clone, Debug)]
pub struct BarnesHutSummation {
    opening_angle: Real,
    leaf_size: usize,
    quadrupole: bool,
    tree: Octree,
    /// The targets sorted along a Morton curve: `key << 32 | index`.
    target_order: Vec<u64>,
    /// The radix sort's second buffer.
    sort_scratch: Vec<u64>,
    /// The velocities in the order of `target_order`.
    sorted_out: Vec<Vec3>,
    /// The build of the group traversal this CPU runs.
    build: TraversalBuild,
}

/// Which build of the group traversal runs: the same source compiled three ways, each behind
/// the proof that the CPU has it. The portable and AVX2 builds give the same bits, and so do
/// all three for the local expansions; the tree's AVX-512 build fuses its far field's
/// multiply-adds, a few units in the last place away (`tests/fast_biot_savart.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum TraversalBuild {
    Portable,
    Avx2(Avx2),
    /// 32 vector registers instead of 16: measured 8 to 12 % faster than the AVX2 build on
    /// 60 000 x 60 000 (Intel Xeon, AVX-512).
    Avx512(Avx512),
}

impl TraversalBuild {
    /// The widest build this CPU supports.
    pub(crate) fn detect() -> Self {
        match (Avx512::detect(), Avx2::detect()) {
            (Some(proof), _) => Self::Avx512(proof),
            (None, Some(proof)) => Self::Avx2(proof),
            (None, None) => Self::Portable,
        }
    }

    /// `portable`, `avx2` or `avx512`.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Self::Portable => "portable",
            Self::Avx2(_) => "avx2",
            Self::Avx512(_) => "avx512",
        }
    }
}

/// `opening_angle` if it is in `(0, max]`, else an error naming the field.
pub(crate) fn check_opening_angle(opening_angle: Real, max: Real) -> Result<(), SimError> {
    if opening_angle > 0.0 && opening_angle <= max {
        Ok(())
    } else {
        Err(SimError::invalid(
            "opening_angle",
            opening_angle,
            format!("a number in (0, {max}]"),
        ))
    }
}

/// `value` if it is in `1..=max`, else an error naming `field`.
pub(crate) fn check_count(field: &str, value: usize, max: usize) -> Result<(), SimError> {
    if (1..=max).contains(&value) {
        Ok(())
    } else {
        Err(SimError::invalid(field, value, format!("an integer in 1..={max}")))
    }
}

impl BarnesHutSummation {
    /// The default opening angle `theta` (dimensionless).
    pub const DEFAULT_OPENING_ANGLE: Real = 0.7;
    /// The default largest number of vortices in a leaf.
    pub const DEFAULT_LEAF_SIZE: usize = 32;
    /// The largest opening angle accepted (dimensionless).
    pub const MAX_OPENING_ANGLE: Real = 1.0;
    /// The largest leaf size accepted.
    pub const MAX_LEAF_SIZE: usize = 4096;

    /// A tree code with opening angle `opening_angle` (`theta`, dimensionless, in `(0, 1]`)
    /// and at most `leaf_size` vortices per leaf (in `1..=4096`).
    pub fn new(opening_angle: Real, leaf_size: usize) -> Result<Self, SimError> {
        check_opening_angle(opening_angle, Self::MAX_OPENING_ANGLE)?;
        check_count("leaf_size", leaf_size, Self::MAX_LEAF_SIZE)?;
        Ok(Self {
            opening_angle,
            leaf_size,
            quadrupole: true,
            tree: Octree::default(),
            target_order: Vec::new(),
            sort_scratch: Vec::new(),
            sorted_out: Vec::new(),
            build: TraversalBuild::detect(),
        })
    }

    /// With (`true`, the default) or without the quadrupole term (monopole and dipole only).
    pub fn with_quadrupole(mut self, quadrupole: bool) -> Self {
        self.quadrupole = quadrupole;
        self
    }

    /// The portable build of the summation even on a CPU with AVX2 (the same bits as the
    /// AVX2 build; for tests and measurements).
    pub fn portable(mut self) -> Self {
        self.build = TraversalBuild::Portable;
        self
    }

    /// At most the AVX2 build, even on a CPU with AVX-512 (the portable bits; for tests and
    /// measurements).
    pub fn at_most_avx2(mut self) -> Self {
        if let TraversalBuild::Avx512(proof) = self.build {
            self.build = TraversalBuild::Avx2(proof.avx2());
        }
        self
    }

    /// The name of the build of the group traversal in use: `portable`, `avx2` or `avx512`.
    pub fn build_name(&self) -> &'static str {
        self.build.name()
    }

    /// The opening angle `theta` (dimensionless).
    pub fn opening_angle(&self) -> Real {
        self.opening_angle
    }

    /// The largest number of vortices in a leaf.
    pub fn leaf_size(&self) -> usize {
        self.leaf_size
    }

    /// Whether the quadrupole term is evaluated.
    pub fn quadrupole(&self) -> bool {
        self.quadrupole
    }
}

impl Default for BarnesHutSummation {
    /// The measured defaults ([`DEFAULT_OPENING_ANGLE`](Self::DEFAULT_OPENING_ANGLE),
    /// [`DEFAULT_LEAF_SIZE`](Self::DEFAULT_LEAF_SIZE), with the quadrupole).
    fn default() -> Self {
        Self::new(Self::DEFAULT_OPENING_ANGLE, Self::DEFAULT_LEAF_SIZE).expect("valid defaults")
    }
}

impl BiotSavartSummation for BarnesHutSummation {
    fn name(&self) -> &'static str {
        "tree"
    }

    fn velocities(&mut self, vortices: &VortexParticles, targets: &[Vec3], core_radius_m: Real, out: &mut [Vec3]) {
        let n = out.len().min(targets.len());
        let (out, targets) = (&mut out[..n], &targets[..n]);
        if vortices.is_empty() {
            out.fill(Vec3::zeros());
            return;
        }
        self.tree.build(vortices, self.leaf_size, self.opening_angle);
        sort_targets(targets, &mut self.target_order, &mut self.sort_scratch);
        self.sorted_out.clear();
        self.sorted_out.resize(n, Vec3::zeros());
        let tree = &self.tree;
        let eps2 = core_radius_m * core_radius_m;
        let quadrupole = self.quadrupole;
        let build = self.build;
        let task = GROUP * GROUPS_PER_TASK;
        self.sorted_out
            .par_chunks_mut(task)
            .zip(self.target_order.par_chunks(task))
            .for_each(|(out, order)| match build {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: an `Avx512` exists only when the CPU reports AVX-512 F and VL, FMA
                // and AVX2 (`Avx512::detect`).
                TraversalBuild::Avx512(_proof) => unsafe {
                    evaluate_task_avx512(tree, targets, order, out, eps2, quadrupole)
                },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: an `Avx2` exists only when the CPU reports AVX2 (`Avx2::detect`).
                TraversalBuild::Avx2(_proof) => unsafe {
                    evaluate_task_avx2(tree, targets, order, out, eps2, quadrupole)
                },
                _ => evaluate_task::<Separate>(tree, targets, order, out, eps2, quadrupole),
            });
        for (&key, u) in self.target_order.iter().zip(&self.sorted_out) {
            out[(key & 0xffff_ffff) as usize] = *u;
        }
    }
}

/// [`evaluate_task`] compiled for AVX2: the groups' 8 lanes fill one 256-bit register. The
/// same source as the portable build, with no fused multiply-add, so the same bits.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn evaluate_task_avx2(
    tree: &Octree,
    targets: &[Vec3],
    order: &[u64],
    out: &mut [Vec3],
    eps2: Real,
    quadrupole: bool,
) {
    evaluate_task::<Separate>(tree, targets, order, out, eps2, quadrupole);
}

/// [`evaluate_task`] compiled for AVX-512 F and VL with FMA: the same 8-lane arithmetic with
/// 32 vector registers, so fewer spills in the expansion's many terms, and the far field's
/// products and sums fused (about 12 % faster at 59 319 x 59 319). The near field is the
/// portable arithmetic; the far field's single roundings put the result a few units in f32's
/// last place from the portable and AVX2 builds (which agree bit for bit), and it is the same
/// for any thread count.
///
/// # Safety
/// The CPU must support AVX-512 F and VL, FMA and AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,avx512f,avx512vl")]
unsafe fn evaluate_task_avx512(
    tree: &Octree,
    targets: &[Vec3],
    order: &[u64],
    out: &mut [Vec3],
    eps2: Real,
    quadrupole: bool,
) {
    evaluate_task::<Fused>(tree, targets, order, out, eps2, quadrupole);
}

/// The velocities (with the `1 / 4 pi`) at the sorted targets `order` of one task, group by
/// group, into `out`.
#[inline(always)]
fn evaluate_task<F: MulAdd>(
    tree: &Octree,
    targets: &[Vec3],
    order: &[u64],
    out: &mut [Vec3],
    eps2: Real,
    quadrupole: bool,
) {
    for (out, order) in out.chunks_mut(GROUP).zip(order.chunks(GROUP)) {
        let mut t = Lanes::default();
        for l in 0..GROUP {
            // A partial group repeats its last target in the spare lanes.
            let p = targets[(order[l.min(order.len() - 1)] & 0xffff_ffff) as usize];
            (t.x[l], t.y[l], t.z[l]) = (p.x, p.y, p.z);
        }
        let u = group_velocity::<F>(tree, &t, eps2, quadrupole);
        for (l, o) in out.iter_mut().enumerate() {
            *o = Vec3::new(u.x[l], u.y[l], u.z[l]) * (1.0 / (4.0 * PI));
        }
    }
}

/// Sorts the targets along a Morton (Z-order) curve of 1024^3 cells over their bounding box
/// into `order` (`key << 32 | index`, in increasing order, so that ties go by index):
/// consecutive targets are close, and a group of [`GROUP`] of them is small. A stable
/// least-significant-digit radix sort of the 30-bit keys in three passes of 10 bits, with
/// `scratch` as the second buffer: the order of sorting the `u64`s, in linear time.
pub(crate) fn sort_targets(targets: &[Vec3], order: &mut Vec<u64>, scratch: &mut Vec<u64>) {
    let mut min = [Real::INFINITY; 3];
    let mut max = [Real::NEG_INFINITY; 3];
    for t in targets {
        for a in 0..3 {
            min[a] = min[a].min(t[a]);
            max[a] = max[a].max(t[a]);
        }
    }
    let scale = [0, 1, 2].map(|a| {
        let extent = max[a] - min[a];
        if extent > 0.0 { 1023.0 / extent } else { 0.0 }
    });
    /// The 10 low bits of `v` spread to every third bit.
    fn spread(v: u64) -> u64 {
        let mut v = v & 0x3ff;
        v = (v | (v << 16)) & 0x0300_00ff;
        v = (v | (v << 8)) & 0x0300_f00f;
        v = (v | (v << 4)) & 0x030c_30c3;
        (v | (v << 2)) & 0x0924_9249
    }
    order.clear();
    order.par_extend(targets.par_iter().enumerate().map(|(i, t)| {
        let cell = [0, 1, 2].map(|a| (((t[a] - min[a]) * scale[a]) as u64).min(1023));
        let key = spread(cell[0]) | (spread(cell[1]) << 1) | (spread(cell[2]) << 2);
        (key << 32) | i as u64
    }));
    scratch.clear();
    scratch.resize(order.len(), 0);
    let mut start = [0usize; 1024];
    for pass in 0..3 {
        let shift = 32 + 10 * pass;
        let digit = |k: u64| ((k >> shift) & 1023) as usize;
        start.fill(0);
        for &k in order.iter() {
            start[digit(k)] += 1;
        }
        let mut sum = 0;
        for s in &mut start {
            (*s, sum) = (sum, sum + *s);
        }
        for &k in order.iter() {
            let slot = &mut start[digit(k)];
            scratch[*slot] = k;
            *slot += 1;
        }
        std::mem::swap(order, scratch);
    }
    debug_assert!(order.is_sorted(), "the radix passes sort the keys");
}

/// `sum_k s_k x K(t - x_k)` at the targets of a group by one stackless depth-first traversal:
/// a node far enough from the group's bounding box (so from each of its targets) is
/// expanded and skipped, a near leaf summed exactly, a near inner node opened (its first
/// child is the next node).
#[inline(always)]
fn group_velocity<F: MulAdd>(tree: &Octree, t: &Lanes, eps2: Real, quadrupole: bool) -> Lanes {
    let lo = [t.x, t.y, t.z].map(|c| c.iter().copied().fold(Real::INFINITY, Real::min));
    let hi = [t.x, t.y, t.z].map(|c| c.iter().copied().fold(Real::NEG_INFINITY, Real::max));
    let nodes = &tree.nodes[..];
    let sorted = tree.sorted();
    let mut u = Lanes::default();
    let mut i = 0;
    while i < nodes.len() {
        let node = &nodes[i];
        let c = node.centre;
        let mut r2 = 0.0;
        for a in 0..3 {
            let gap = (lo[a] - c[a]).max(c[a] - hi[a]).max(0.0);
            r2 += gap * gap;
        }
        if r2 > node.open2 {
            if quadrupole {
                far_field_group::<true, F>(&node.moments, c, t, eps2, &mut u);
            } else {
                far_field_group::<false, F>(&node.moments, c, t, eps2, &mut u);
            }
        } else if node.leaf {
            near_field_group(sorted.range(node.lo as usize, node.hi as usize), t, eps2, &mut u);
        } else {
            i += 1;
            continue;
        }
        i = node.skip as usize;
    }
    u
}
