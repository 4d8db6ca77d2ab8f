//! A target-clustered Biot-Savart sum for few vortices and many targets (MCVSPH's 1 % of
//! samples at every fluid particle): [`LocalExpansionSummation`], behind the same
//! [`BiotSavartSummation`] trait as the exact [`DirectSummation`](crate::DirectSummation)
//! and the Barnes-Hut [`BarnesHutSummation`](crate::BarnesHutSummation).
//!
//! The Barnes-Hut tree groups the *vortices*; with a few hundred of them it opens almost
//! every node. Here the *targets* are grouped: they are sorted along a Morton curve and cut
//! into the leaves of the octree of their Morton cells (a cell with more than `box_size`
//! targets is split into its eight children, and consecutive small children are merged up to
//! `box_size`), and at each leaf ("box") every vortex far
//! enough from it contributes the second-order Taylor expansion of its field about the box's
//! centre, once, instead of one exact interaction per target: the sink side of a fast
//! multipole method (the "local expansion" at the sink cell; Dehnen 2014, Comput. Astrophys.
//! Cosmol. 1:1, section 2), taken from single vortices, without multipoles of the sources.
//! The near vortices are summed exactly at each target, with the tree code's leaf kernel.
//!
//! With `r = c - x_k` (box centre minus vortex), `q = |r|^2 + eps^2`, `a = q^(-3/2)`,
//! `b = 3 q^(-5/2)`, `e = 15 q^(-7/2)` and a target `t = c + d`, the Taylor series of the
//! regularised kernel `K(r) = r / q^(3/2)` (Jacobian `a I - b r r^T`, Hessian
//! `-b (delta_ij r_l + delta_il r_j + delta_jl r_i) + e r_i r_j r_l`) is
//!
//! `K(r + d) = r a + d a - r (r . d) b - d (r . d) b - (1/2) r |d|^2 b + (1/2) r (r . d)^2 e + O(|d|^3)`,
//!
//! so that the far vortices' `sum_k s_k x K(t - x_k)`, with `w_k = s_k x r`, is
//!
//! `u(d) = U + A x d - B d - (C d) x d - (1/2) |d|^2 W + (1/2) E[d, d]`,
//!
//! `U = sum a w`, `A = sum a s`, `B = sum b w r^T`, `C = sum b s r^T`, `W = sum b w`,
//! `E_ijl = sum e w_i r_j r_l`: 45 numbers per box, accumulated once per box and vortex.
//!
//! - **Acceptance**: a vortex is far from a box when `2 rho < theta |r|`, `rho` the largest
//!   distance of the box's targets from its centre (the centre of their bounding box) and
//!   `theta` the opening angle; then `|d| / |r| < theta / 2` at every target, the bound of the
//!   tree code's expansion at the same `theta`, and the first neglected term is at most about
//!   `4 (theta / 2)^3` of that vortex's field (the worst direction; 0.13 at `theta` = 0.6, the
//!   error of the sum being far smaller, below). A vortex within 10 um of a box centre is
//!   always near. A box of at most `GROUP` (8) targets is summed exactly (the expansion would
//!   cost more than it saves).
//! - **Defaults**, measured against `DirectSummation` in f32 (`tests/fast_biot_savart.rs`,
//!   and the measurement there): `theta = 0.6`, at most 128 targets per box. On random
//!   zero-mean strengths (the hardest sets) the relative RMS error is about 4e-3 from 50 to
//!   40 000 vortices; 593 vortices at 59 319 targets (a jittered lattice, MCVSPH's 1 % of the
//!   benchmark) take 0.52 of the direct sum's time, 2 373 vortices 0.32 (one run; the tables
//!   in `docs/methods.md` section 10.4).
//! - **Two levels** from [`DEFAULT_TWO_LEVEL_FROM_TARGETS`] (120 000) targets on: one level
//!   costs every box a pass over every vortex, boxes times vortices, which at a fixed share
//!   of samples grows as the square of the fluid count (measured at 1 %: 41 to 68 ns per
//!   target at 59 319 targets, 221 to 332 ns at a million). The job's targets
//!   are then also cut into units, the octree leaves of at most 16 boxes' targets. A unit
//!   takes every vortex far from it (the boxes' criterion with the unit's centre and radius)
//!   into its own expansion, once, and hands the others to its boxes as their candidates;
//!   each box adds the unit's expansion moved to its centre (exactly, as a polynomial of
//!   degree two: `crate::local_polynomial`, the local-to-local translation of a fast
//!   multipole method) to its own expansion of the far candidates, and sums the near ones
//!   exactly. Every far vortex is still expanded about a centre it is far from by the same
//!   criterion, so the error is of the same size (4.36e-3 against 4.35e-3 for one level on a
//!   64 000-target lattice, `tests/fast_biot_savart.rs`). At a million targets and 10 000
//!   vortices this is 0.40 of one level's time; below about 100 000 targets a unit's near
//!   sphere holds most of a compact set, and the second level only adds its pass.
//! - **Determinism**: the boxes follow from the target set alone, each box sums in a fixed
//!   order, and work items of up to `BOXES_PER_TASK` (8) boxes' worth of targets run in
//!   parallel (in two levels, jobs of at least two units, units cut at a job's end; the jobs
//!   follow from the target count and the parameters alone), so the result is the same for
//!   any thread count. The portable, AVX2 and AVX-512
//!   builds are the same source without fused multiply-adds: the same bits.
//! - **No allocation** once the buffers have grown: the per-job buffers of near vortices,
//!   target groups and leaves (in two levels also the units and their candidates) are
//!   reserved for the whole vortex set and the largest work item (in two levels, the largest
//!   job) at each call, so that a later call of the same or smaller sizes allocates nothing,
//!   whatever the geometry.

use crate::biot_savart::{BiotSavartSummation, LANES, VortexArrays, VortexParticles, horizontal_sum};
use crate::local_polynomial::{LocalPolynomial, pair_products};
use crate::tree_summation::{
    GROUP, Lanes, TraversalBuild, check_count, check_opening_angle, near_field_group, sort_targets,
};
use rayon::prelude::*;
use sph_core::real::PI;
use sph_core::{Real, SimError, Vec3};

/// The default number of targets per box.
pub const DEFAULT_BOX_SIZE: usize = 128;

/// The default fewest targets for the two-level sum (units of 16 boxes taking their far
/// vortices once, shifted to their boxes): below about 100 000 targets on a compact set, a
/// unit's near sphere holds most of the set and the second level saves nothing.
pub const DEFAULT_TWO_LEVEL_FROM_TARGETS: usize = 120_000;

/// The most targets of a unit of the two-level sum, in boxes.
const UNIT_BOXES: usize = 16;

/// Work items hold `BOXES_PER_TASK x box_size` consecutive sorted targets (a box cut by an
/// item's end becomes two).
const BOXES_PER_TASK: usize = 8;

/// The most scratch buffers of a call: the work items are dealt to at most this many
/// parallel jobs, each of consecutive items with one scratch, so that the scratch (whose
/// squared distances hold one entry per vortex) does not grow as items times vortices, about
/// `N_f^2 / 25 000` bytes at 1 % of samples with one scratch per item (40 bytes per fluid
/// particle at a million).
const MAX_SCRATCH: usize = 64;

/// The smallest distance of a far vortex from a box centre (m): closer vortices are summed
/// exactly. Below it `q^(-7/2)` of the expansion overflows f32 without a core (at `q` near
/// `1e-11 m^2`); only a box of coincident or nearly coincident targets meets it.
const MIN_FAR_DISTANCE_M: Real = 1e-5;

/// The number of far-field coefficients of a box: `U` (3), `A` (3), `B` (9), `C` (9), `W` (3)
/// and `E` (3 x 6, symmetric in its last two indices).
const COEFFICIENTS: usize = 45;

/// A target-clustered Biot-Savart sum: the far vortices of each box of targets through a
/// second-order local Taylor expansion about the box's centre, the near ones exactly (module
/// documentation for the equations, the acceptance criterion and the defaults).
#[derive(Clone, Debug)]
pub struct LocalExpansionSummation {
    opening_angle: Real,
    box_size: usize,
    /// The targets sorted along a Morton curve: `key << 32 | index`.
    target_order: Vec<u64>,
    /// The radix sort's second buffer.
    sort_scratch: Vec<u64>,
    /// The velocities in the order of `target_order`.
    sorted_out: Vec<Vec3>,
    /// One scratch per parallel job.
    scratch: Vec<BoxScratch>,
    /// The most parallel jobs, [`MAX_SCRATCH`] (fewer in tests).
    max_jobs: usize,
    /// The fewest targets for the two-level sum.
    two_level_from_targets: usize,
    build: TraversalBuild,
}

/// The buffers of one parallel job (its work items, or in two levels its units, one after
/// the other): the box's targets in groups of [`GROUP`] lanes, the near vortices of the box
/// at hand, the squared distances of every vortex from its centre, and in two levels the
/// job's units and the unit's candidates.
#[derive(Clone, Debug, Default)]
struct BoxScratch {
    leaves: Vec<(u32, u32)>,
    groups: Vec<Lanes>,
    near: [Vec<Real>; 6],
    dist2: Vec<Real>,
    /// The two-level sum's units of the job.
    units: Vec<(u32, u32)>,
    /// The two-level sum's vortices near the unit at hand (padded to [`LANES`]).
    candidates: [Vec<Real>; 6],
}

impl BoxScratch {
    /// Room for every vortex (`padded` entries) near and for the leaves and groups of
    /// `targets` targets (a box of one finest Morton cell may hold more than `box_size`), so
    /// that no box of a call of these sizes allocates.
    fn reserve(&mut self, padded: usize, targets: usize) {
        for a in &mut self.near {
            a.reserve(padded.saturating_sub(a.len()));
        }
        self.dist2.reserve(padded.saturating_sub(self.dist2.len()));
        self.groups
            .reserve((targets / GROUP + 1).saturating_sub(self.groups.len()));
        self.leaves.reserve(targets.saturating_sub(self.leaves.len()));
    }

    /// Room for the two-level sum of a job of `targets` targets over `padded` vortex entries.
    fn reserve_two_level(&mut self, padded: usize, targets: usize) {
        self.reserve(padded, targets);
        for a in &mut self.candidates {
            a.reserve(padded.saturating_sub(a.len()));
        }
        self.units.reserve(targets.saturating_sub(self.units.len()));
    }
}

impl LocalExpansionSummation {
    /// The default opening angle `theta` (dimensionless).
    pub const DEFAULT_OPENING_ANGLE: Real = 0.6;
    /// The largest opening angle accepted (dimensionless).
    pub const MAX_OPENING_ANGLE: Real = 1.0;
    /// The largest box size accepted.
    pub const MAX_BOX_SIZE: usize = 4096;

    /// A sum with opening angle `opening_angle` (`theta`, dimensionless, in `(0, 1]`) and at
    /// most `box_size` targets per box (in `1..=4096`).
    pub fn new(opening_angle: Real, box_size: usize) -> Result<Self, SimError> {
        check_opening_angle(opening_angle, Self::MAX_OPENING_ANGLE)?;
        check_count("box_size", box_size, Self::MAX_BOX_SIZE)?;
        Ok(Self {
            opening_angle,
            box_size,
            target_order: Vec::new(),
            sort_scratch: Vec::new(),
            sorted_out: Vec::new(),
            scratch: Vec::new(),
            max_jobs: MAX_SCRATCH,
            two_level_from_targets: DEFAULT_TWO_LEVEL_FROM_TARGETS,
            build: TraversalBuild::detect(),
        })
    }

    /// The two-level sum from `target_count` targets on (at least 1; `usize::MAX` never),
    /// instead of [`DEFAULT_TWO_LEVEL_FROM_TARGETS`]: the targets are also cut into units of
    /// up to 16 boxes, each unit takes the vortices far from it once into a local expansion
    /// that its boxes receive shifted to their centres (exactly: a polynomial), and its boxes
    /// consider only the vortices near the unit. The same accuracy criterion at both levels.
    pub fn with_two_levels_from(mut self, target_count: usize) -> Self {
        self.two_level_from_targets = target_count.max(1);
        self
    }

    /// The fewest targets for the two-level sum.
    pub fn two_level_from_targets(&self) -> usize {
        self.two_level_from_targets
    }

    /// The portable build even on a CPU with AVX2 or AVX-512 (the same bits; for tests and
    /// measurements).
    pub fn portable(mut self) -> Self {
        self.build = TraversalBuild::Portable;
        self
    }

    /// The name of the build in use: `portable`, `avx2` or `avx512`.
    pub fn build_name(&self) -> &'static str {
        self.build.name()
    }

    /// The opening angle `theta` (dimensionless).
    pub fn opening_angle(&self) -> Real {
        self.opening_angle
    }

    /// The most targets in a box.
    pub fn box_size(&self) -> usize {
        self.box_size
    }
}

impl Default for LocalExpansionSummation {
    /// The measured defaults ([`DEFAULT_OPENING_ANGLE`](Self::DEFAULT_OPENING_ANGLE),
    /// [`DEFAULT_BOX_SIZE`]).
    fn default() -> Self {
        Self::new(Self::DEFAULT_OPENING_ANGLE, DEFAULT_BOX_SIZE).expect("valid defaults")
    }
}

impl BiotSavartSummation for LocalExpansionSummation {
    fn name(&self) -> &'static str {
        "local"
    }

    fn velocities(&mut self, vortices: &VortexParticles, targets: &[Vec3], core_radius_m: Real, out: &mut [Vec3]) {
        let n = out.len().min(targets.len());
        let (out, targets) = (&mut out[..n], &targets[..n]);
        if vortices.is_empty() || n == 0 {
            out.fill(Vec3::zeros());
            return;
        }
        sort_targets(targets, &mut self.target_order, &mut self.sort_scratch);
        self.sorted_out.clear();
        self.sorted_out.resize(n, Vec3::zeros());
        let task = self.box_size * BOXES_PER_TASK;
        let tasks = n.div_ceil(task);
        let v = vortices.arrays();
        let count = vortices.len();
        let two_level = n >= self.two_level_from_targets;
        let unit = two_level.then_some(self.box_size * UNIT_BOXES);
        // Consecutive work items per job, so that there are at most `max_jobs` jobs, and in
        // two levels at least two units per job (units are cut at a job's end). The job's
        // size follows from the target count and the parameters alone.
        let job = (tasks.div_ceil(tasks.min(self.max_jobs)) * task).max(unit.map_or(0, |u| 2 * u));
        let jobs = n.div_ceil(job);
        if self.scratch.len() < jobs {
            self.scratch.resize_with(jobs, BoxScratch::default);
        }
        for scratch in &mut self.scratch[..jobs] {
            if two_level {
                scratch.reserve_two_level(v.x.len(), job);
            } else {
                scratch.reserve(v.x.len(), task);
            }
        }
        let eps2 = core_radius_m * core_radius_m;
        let (theta, box_size, build) = (self.opening_angle, self.box_size, self.build);
        self.sorted_out
            .par_chunks_mut(job)
            .zip(self.target_order.par_chunks(job))
            .zip(self.scratch[..jobs].par_iter_mut())
            .for_each(|((out, order), scratch)| {
                let shared = BoxTask {
                    v,
                    count,
                    targets,
                    eps2,
                    theta,
                    box_size,
                };
                match build {
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: an `Avx512` exists only when the CPU reports AVX-512 F and VL
                    // and AVX2 (`Avx512::detect`).
                    TraversalBuild::Avx512(_proof) => unsafe {
                        evaluate_job_avx512(&shared, order, out, scratch, task, unit)
                    },
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: an `Avx2` exists only when the CPU reports AVX2
                    // (`Avx2::detect`).
                    TraversalBuild::Avx2(_proof) => unsafe {
                        evaluate_job_avx2(&shared, order, out, scratch, task, unit)
                    },
                    _ => evaluate_job(&shared, order, out, scratch, task, unit),
                }
            });
        for (&key, u) in self.target_order.iter().zip(&self.sorted_out) {
            out[(key & 0xffff_ffff) as usize] = *u;
        }
    }
}

/// What every box of a call shares.
struct BoxTask<'a> {
    v: VortexArrays<'a>,
    count: usize,
    targets: &'a [Vec3],
    eps2: Real,
    theta: Real,
    box_size: usize,
}

/// [`evaluate_job`] compiled for AVX2 (no fused multiply-add: the portable bits).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn evaluate_job_avx2(
    task: &BoxTask<'_>,
    order: &[u64],
    out: &mut [Vec3],
    scratch: &mut BoxScratch,
    item: usize,
    unit: Option<usize>,
) {
    evaluate_job(task, order, out, scratch, item, unit);
}

/// [`evaluate_job`] compiled for AVX-512 F and VL (32 vector registers; no fused
/// multiply-add: the portable bits).
///
/// # Safety
/// The CPU must support AVX-512 F and VL and AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f,avx512vl")]
unsafe fn evaluate_job_avx512(
    task: &BoxTask<'_>,
    order: &[u64],
    out: &mut [Vec3],
    scratch: &mut BoxScratch,
    item: usize,
    unit: Option<usize>,
) {
    evaluate_job(task, order, out, scratch, item, unit);
}

/// The velocities (with the `1 / 4 pi`) at the sorted targets `order` of one job into `out`:
/// its work items of `item` targets one after the other (the same items, so the same boxes
/// and bits, as one job per item), or with `unit`, its units of at most that many targets
/// (the two-level sum; a unit cut by the job's end becomes two).
#[inline(always)]
fn evaluate_job(
    task: &BoxTask<'_>,
    order: &[u64],
    out: &mut [Vec3],
    scratch: &mut BoxScratch,
    item: usize,
    unit: Option<usize>,
) {
    match unit {
        None => {
            for (out, order) in out.chunks_mut(item).zip(order.chunks(item)) {
                evaluate_task(task, order, out, scratch);
            }
        }
        Some(unit) => evaluate_units(task, order, out, scratch, unit),
    }
}

/// The velocities (with the `1 / 4 pi`) at the sorted targets `order` of one work item, box
/// by box, into `out`.
#[inline(always)]
fn evaluate_task(task: &BoxTask<'_>, order: &[u64], out: &mut [Vec3], scratch: &mut BoxScratch) {
    let mut leaves = std::mem::take(&mut scratch.leaves);
    leaves.clear();
    octree_leaves(order, 0, 30, task.box_size, &mut leaves);
    for &(lo, hi) in &leaves {
        let (lo, hi) = (lo as usize, hi as usize);
        box_velocities(
            task,
            (task.v, task.count),
            &order[lo..hi],
            scratch,
            &mut out[lo..hi],
            None,
        );
    }
    scratch.leaves = leaves;
}

/// The two-level sum over the sorted targets `order` of one job: the job is cut into the
/// leaves of the targets' octree with at most `unit` targets (as the boxes are, at a larger
/// size); each unit takes every vortex far from it (the boxes' criterion with the unit's
/// centre and radius) into its local expansion, once, and gathers the others as its
/// candidates; each of its boxes then takes the far candidates into its own expansion, adds
/// the unit's shifted to its centre, and sums the near candidates exactly. A unit of one box
/// is that box, summed as in the one-level sum.
#[inline(always)]
fn evaluate_units(task: &BoxTask<'_>, order: &[u64], out: &mut [Vec3], scratch: &mut BoxScratch, unit: usize) {
    let mut units = std::mem::take(&mut scratch.units);
    let mut leaves = std::mem::take(&mut scratch.leaves);
    let mut candidates = std::mem::take(&mut scratch.candidates);
    units.clear();
    octree_leaves(order, 0, 30, unit, &mut units);
    let v = task.v;
    for &(unit_lo, unit_hi) in &units {
        let (order, out) = (
            &order[unit_lo as usize..unit_hi as usize],
            &mut out[unit_lo as usize..unit_hi as usize],
        );
        leaves.clear();
        octree_leaves(order, 0, 30, task.box_size, &mut leaves);
        if leaves.len() == 1 {
            box_velocities(task, (v, task.count), order, scratch, out, None);
            continue;
        }
        let (c, rho2) = centre_and_radius2(task.targets, order);
        let near2 = near_distance2(rho2, task.theta);
        scratch.dist2.resize(v.x.len(), 0.0);
        let inherited =
            LocalPolynomial::from_coefficients(&far_coefficients(v, c, task.eps2, near2, &mut scratch.dist2));
        let count = scratch.dist2[..task.count].iter().filter(|&&d| d <= near2).count();
        // Padding: zero strength at the origin, which adds exactly zero (as in
        // `VortexParticles`).
        for a in &mut candidates {
            a.clear();
            a.resize(count.next_multiple_of(LANES), 0.0);
        }
        let mut m = 0;
        for k in 0..task.count {
            if scratch.dist2[k] <= near2 {
                for (a, src) in candidates.iter_mut().zip([v.x, v.y, v.z, v.sx, v.sy, v.sz]) {
                    a[m] = src[k];
                }
                m += 1;
            }
        }
        let [x, y, z, sx, sy, sz] = &candidates;
        let near = VortexArrays { x, y, z, sx, sy, sz };
        for &(lo, hi) in &leaves {
            let (lo, hi) = (lo as usize, hi as usize);
            box_velocities(
                task,
                (near, count),
                &order[lo..hi],
                scratch,
                &mut out[lo..hi],
                Some((&inherited, c)),
            );
        }
    }
    scratch.units = units;
    scratch.leaves = leaves;
    scratch.candidates = candidates;
}

/// The centre of the bounding box of the targets `order` and the largest squared distance
/// of one of them from it.
fn centre_and_radius2(targets: &[Vec3], order: &[u64]) -> ([Real; 3], Real) {
    let mut lo = [Real::INFINITY; 3];
    let mut hi = [Real::NEG_INFINITY; 3];
    for &key in order {
        let p = targets[(key & 0xffff_ffff) as usize];
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let c = [0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a]));
    let rho2 = order.iter().fold(0.0 as Real, |r, &key| {
        let p = targets[(key & 0xffff_ffff) as usize];
        let (dx, dy, dz) = (p.x - c[0], p.y - c[1], p.z - c[2]);
        r.max(dx * dx + dy * dy + dz * dz)
    });
    (c, rho2)
}

/// The squared distance from a centre within which a vortex is near a box or unit of squared
/// radius `rho2`: far when `2 rho < theta |r|`, and never within [`MIN_FAR_DISTANCE_M`] of the
/// centre (a box of coincident targets has `rho = 0`).
#[inline(always)]
fn near_distance2(rho2: Real, theta: Real) -> Real {
    (4.0 * rho2 / (theta * theta)).max(MIN_FAR_DISTANCE_M * MIN_FAR_DISTANCE_M)
}

/// The boxes over `order` (sorted keys `key << 32 | index`, all in one Morton cell of
/// `30 - shift` leading key bits), as ranges offset by `base`, in order: a cell with at most
/// `max` targets (or a finest cell) is a box; a fuller one is split into its eight children,
/// and consecutive children of at most `max` targets together are merged into one box. The
/// merge keeps the boxes' occupancy between about `max / 2` and `max` whatever the resolution
/// (octree cells alone hold between `max / 8` and `max`, which at a million targets was a
/// quarter of `max`, and four times the expansions); a merged box lies in its parent cell.
fn octree_leaves(order: &[u64], base: usize, shift: u32, max: usize, out: &mut Vec<(u32, u32)>) {
    if order.len() <= max || shift == 0 {
        out.push((base as u32, (base + order.len()) as u32));
        return;
    }
    let child = shift - 3;
    let cell = |k: u64| (k >> 32) >> child;
    let mut pending: Option<(usize, usize)> = None;
    let mut lo = 0;
    while lo < order.len() {
        let c = cell(order[lo]);
        let hi = lo + order[lo..].partition_point(|&k| cell(k) == c);
        if hi - lo <= max {
            pending = match pending {
                Some((start, _)) if hi - start <= max => Some((start, hi)),
                Some((start, end)) => {
                    out.push(((base + start) as u32, (base + end) as u32));
                    Some((lo, hi))
                }
                None => Some((lo, hi)),
            };
        } else {
            if let Some((start, end)) = pending.take() {
                out.push(((base + start) as u32, (base + end) as u32));
            }
            octree_leaves(&order[lo..hi], base + lo, child, max, out);
        }
        lo = hi;
    }
    if let Some((start, end)) = pending {
        out.push(((base + start) as u32, (base + end) as u32));
    }
}

/// The velocities at the targets `order` of one box into `out`: the far vortices' local
/// expansion about the box's centre plus the near vortices' exact sum, in groups of
/// [`GROUP`] targets (a partial group repeats its last target in the spare lanes). The
/// vortices are `vortices` (arrays padded to [`LANES`], and the real count); with
/// `inherited`, the two-level sum's unit expansion and its centre are added, shifted to the
/// box's centre.
#[inline(always)]
fn box_velocities(
    task: &BoxTask<'_>,
    vortices: (VortexArrays<'_>, usize),
    order: &[u64],
    scratch: &mut BoxScratch,
    out: &mut [Vec3],
    inherited: Option<(&LocalPolynomial, [Real; 3])>,
) {
    let (v, count) = vortices;
    let scale = 1.0 / (4.0 * PI);
    scratch.groups.clear();
    for chunk in order.chunks(GROUP) {
        let mut g = Lanes::default();
        for l in 0..GROUP {
            let p = task.targets[(chunk[l.min(chunk.len() - 1)] & 0xffff_ffff) as usize];
            (g.x[l], g.y[l], g.z[l]) = (p.x, p.y, p.z);
        }
        scratch.groups.push(g);
    }
    if order.len() <= GROUP {
        // One group: every vortex exactly (and the unit's expansion at each target).
        let mut u = Lanes::default();
        near_field_group(v.range(0, count), &scratch.groups[0], task.eps2, &mut u);
        if let Some((unit, centre)) = inherited {
            add_polynomial_group(unit, centre, &scratch.groups[0], &mut u);
        }
        for (l, o) in out.iter_mut().enumerate() {
            *o = Vec3::new(u.x[l], u.y[l], u.z[l]) * scale;
        }
        return;
    }
    let (c, rho2) = centre_and_radius2(task.targets, order);
    let near2 = near_distance2(rho2, task.theta);
    scratch.dist2.resize(v.x.len(), 0.0);
    let coefficients = far_coefficients(v, c, task.eps2, near2, &mut scratch.dist2);

    let near_count = scratch.dist2[..count].iter().filter(|&&d| d <= near2).count();
    for a in &mut scratch.near {
        a.resize(near_count, 0.0);
    }
    let mut m = 0;
    for k in 0..count {
        if scratch.dist2[k] <= near2 {
            for (a, src) in scratch.near.iter_mut().zip([v.x, v.y, v.z, v.sx, v.sy, v.sz]) {
                a[m] = src[k];
            }
            m += 1;
        }
    }
    let [x, y, z, sx, sy, sz] = &scratch.near;
    let near = VortexArrays { x, y, z, sx, sy, sz };
    let polynomial = inherited.map(|(unit, centre)| {
        let mut p = LocalPolynomial::from_coefficients(&coefficients);
        p.add(&unit.shifted([0, 1, 2].map(|a| c[a] - centre[a])));
        p
    });
    for (out, g) in out.chunks_mut(GROUP).zip(&scratch.groups) {
        let mut u = Lanes::default();
        near_field_group(near, g, task.eps2, &mut u);
        match &polynomial {
            Some(p) => add_polynomial_group(p, c, g, &mut u),
            None => far_field_group(&coefficients, c, g, &mut u),
        }
        for (l, o) in out.iter_mut().enumerate() {
            *o = Vec3::new(u.x[l], u.y[l], u.z[l]) * scale;
        }
    }
}

/// Adds the polynomial `p` about `c` at each target lane of `t` to `u`.
#[inline(always)]
fn add_polynomial_group(p: &LocalPolynomial, c: [Real; 3], t: &Lanes, u: &mut Lanes) {
    for l in 0..GROUP {
        let f = p.at([t.x[l] - c[0], t.y[l] - c[1], t.z[l] - c[2]]);
        u.x[l] += f[0];
        u.y[l] += f[1];
        u.z[l] += f[2];
    }
}

/// The far-field coefficients of a box centred at `c`, in the order `U, A, B, C, W, E` (the
/// module's equations; `B` and `C` row-major, `E` as `E[i][p]` with `p` the symmetric pair
/// `xx, yy, zz, xy, xz, yz`), from every vortex with `|r|^2 > near2`; `dist2` receives every
/// vortex's `|c - x_k|^2`. Over padded arrays in blocks of [`LANES`], one accumulator per
/// lane and coefficient, then a fixed-order horizontal sum (straight-line lane arithmetic:
/// a near vortex is a zero weight, not a branch). Padding has zero strength and adds zero.
#[inline(always)]
fn far_coefficients(
    v: VortexArrays<'_>,
    c: [Real; 3],
    eps2: Real,
    near2: Real,
    dist2: &mut [Real],
) -> [Real; COEFFICIENTS] {
    let mut acc = [[0.0 as Real; LANES]; COEFFICIENTS];
    let blocks =
        v.x.chunks_exact(LANES)
            .zip(v.y.chunks_exact(LANES))
            .zip(v.z.chunks_exact(LANES))
            .zip(v.sx.chunks_exact(LANES))
            .zip(v.sy.chunks_exact(LANES))
            .zip(v.sz.chunks_exact(LANES))
            .zip(dist2.chunks_exact_mut(LANES));
    let lanes = |a: &[Real]| -> [Real; LANES] { std::array::from_fn(|l| a[l]) };
    for ((((((x, y), z), sx), sy), sz), dist2) in blocks {
        // Per-lane quantities first, then one lane loop per coefficient: each loop is one
        // vector operation of the build's width (fixed-size arrays, so that the compiler
        // sees the lane count).
        let (x, y, z) = (lanes(x), lanes(y), lanes(z));
        let (sx, sy, sz) = (lanes(sx), lanes(sy), lanes(sz));
        let r: [[Real; LANES]; 3] = [
            std::array::from_fn(|l| c[0] - x[l]),
            std::array::from_fn(|l| c[1] - y[l]),
            std::array::from_fn(|l| c[2] - z[l]),
        ];
        let r2: [Real; LANES] = std::array::from_fn(|l| r[0][l] * r[0][l] + r[1][l] * r[1][l] + r[2][l] * r[2][l]);
        dist2.copy_from_slice(&r2);
        let s: [[Real; LANES]; 3] = [sx, sy, sz];
        // A near vortex (and padding) gets `1 / q = 0`, so `a = b = e = 0` and it adds
        // exactly zero, also where `q` is zero (a vortex at the centre without a core).
        let inv_q: [Real; LANES] = std::array::from_fn(|l| if r2[l] > near2 { 1.0 / (r2[l] + eps2) } else { 0.0 });
        let a: [Real; LANES] = std::array::from_fn(|l| inv_q[l] * inv_q[l].sqrt());
        let b: [Real; LANES] = std::array::from_fn(|l| 3.0 * a[l] * inv_q[l]);
        let e: [Real; LANES] = std::array::from_fn(|l| 5.0 * b[l] * inv_q[l]);
        let mut w = [[0.0 as Real; LANES]; 3];
        for l in 0..LANES {
            w[0][l] = s[1][l] * r[2][l] - s[2][l] * r[1][l];
            w[1][l] = s[2][l] * r[0][l] - s[0][l] * r[2][l];
            w[2][l] = s[0][l] * r[1][l] - s[1][l] * r[0][l];
        }
        let mut rr = [[0.0 as Real; LANES]; 6];
        for l in 0..LANES {
            rr[0][l] = r[0][l] * r[0][l];
            rr[1][l] = r[1][l] * r[1][l];
            rr[2][l] = r[2][l] * r[2][l];
            rr[3][l] = r[0][l] * r[1][l];
            rr[4][l] = r[0][l] * r[2][l];
            rr[5][l] = r[1][l] * r[2][l];
        }
        for i in 0..3 {
            let (mut bw, mut bs, mut ew) = ([0.0 as Real; LANES], [0.0 as Real; LANES], [0.0 as Real; LANES]);
            for l in 0..LANES {
                acc[i][l] += a[l] * w[i][l];
                acc[3 + i][l] += a[l] * s[i][l];
                bw[l] = b[l] * w[i][l];
                bs[l] = b[l] * s[i][l];
                ew[l] = e[l] * w[i][l];
                acc[24 + i][l] += bw[l];
            }
            for j in 0..3 {
                for l in 0..LANES {
                    acc[6 + 3 * i + j][l] += bw[l] * r[j][l];
                    acc[15 + 3 * i + j][l] += bs[l] * r[j][l];
                }
            }
            for p in 0..6 {
                for l in 0..LANES {
                    acc[27 + 6 * i + p][l] += ew[l] * rr[p][l];
                }
            }
        }
    }
    acc.map(|a| horizontal_sum(&a))
}

/// Adds the far field `U + A x d - B d - (C d) x d - (1/2) |d|^2 W + (1/2) E[d, d]` (without
/// the `1 / 4 pi`) at each target lane of `t`, `d = t - c`, to `u` (lanes in parallel,
/// straight-line vector arithmetic).
#[inline(always)]
fn far_field_group(k: &[Real; COEFFICIENTS], c: [Real; 3], t: &Lanes, u: &mut Lanes) {
    for l in 0..GROUP {
        let d = [t.x[l] - c[0], t.y[l] - c[1], t.z[l] - c[2]];
        let f = far_field_at(k, d);
        u.x[l] += f[0];
        u.y[l] += f[1];
        u.z[l] += f[2];
    }
}

/// The far field at one offset `d` from the box centre.
#[inline(always)]
fn far_field_at(k: &[Real; COEFFICIENTS], d: [Real; 3]) -> [Real; 3] {
    let dd = pair_products(d);
    let norm2 = dd[0] + dd[1] + dd[2];
    let cd = [
        k[15] * d[0] + k[16] * d[1] + k[17] * d[2],
        k[18] * d[0] + k[19] * d[1] + k[20] * d[2],
        k[21] * d[0] + k[22] * d[1] + k[23] * d[2],
    ];
    let a_x_d = cross([k[3], k[4], k[5]], d);
    let cd_x_d = cross(cd, d);
    let mut f = [0.0; 3];
    for i in 0..3 {
        let bd = k[6 + 3 * i] * d[0] + k[7 + 3 * i] * d[1] + k[8 + 3 * i] * d[2];
        let e = &k[27 + 6 * i..33 + 6 * i];
        let edd = e[0] * dd[0] + e[1] * dd[1] + e[2] * dd[2] + e[3] * dd[3] + e[4] * dd[4] + e[5] * dd[5];
        f[i] = k[i] + a_x_d[i] - bd - cd_x_d[i] - 0.5 * norm2 * k[24 + i] + 0.5 * edd;
    }
    f
}

#[inline(always)]
fn cross(a: [Real; 3], b: [Real; 3]) -> [Real; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `s x K(t - x)` in f64.
    fn exact(x: [f64; 3], s: [f64; 3], t: [f64; 3], eps: f64) -> [f64; 3] {
        let r = [t[0] - x[0], t[1] - x[1], t[2] - x[2]];
        let q = r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + eps * eps;
        let f = q.powf(-1.5);
        [
            (s[1] * r[2] - s[2] * r[1]) * f,
            (s[2] * r[0] - s[0] * r[2]) * f,
            (s[0] * r[1] - s[1] * r[0]) * f,
        ]
    }

    /// One far vortex: the expansion's error falls as the cube of `|d| / |r|` (halving `|d|`
    /// divides it by about 8), so every second-order term is there with its sign; a missing
    /// or wrong term would leave an error falling as `|d|` or `|d|^2`.
    #[test]
    fn the_expansion_of_one_vortex_is_third_order_in_the_offset() {
        let x = [0.3f64, -0.2, 0.5];
        let s = [0.7f64, -0.4, 0.9];
        let c = [0.0f64; 3];
        let eps = 0.05f64;
        let mut v = VortexParticles::new();
        v.push(
            Vec3::new(x[0] as Real, x[1] as Real, x[2] as Real),
            Vec3::new(s[0] as Real, s[1] as Real, s[2] as Real),
        );
        let mut dist2 = vec![0.0; LANES];
        let k = far_coefficients(v.arrays(), [0.0; 3], (eps * eps) as Real, 0.0, &mut dist2);
        let dir = [0.48f64, -0.6, 0.64];
        let mut previous = None;
        for size in [0.08f64, 0.04, 0.02] {
            let d = dir.map(|a| a * size);
            let t = [c[0] + d[0], c[1] + d[1], c[2] + d[2]];
            let want = exact(x, s, t, eps);
            let got = far_field_at(&k, d.map(|a| a as Real));
            let err = (0..3).map(|i| (got[i] as f64 - want[i]).powi(2)).sum::<f64>().sqrt();
            let norm = want.iter().map(|a| a * a).sum::<f64>().sqrt();
            let rel = err / norm;
            println!("|d| = {size}: relative error {rel:.3e}");
            if let Some(p) = previous {
                let ratio: f64 = rel / p;
                assert!((0.08..0.2).contains(&ratio), "error ratio {ratio} at |d| = {size}");
            }
            previous = Some(rel);
        }
    }

    /// The boxes over the targets' Morton octree: consecutive, covering, at most `max` targets
    /// unless a finest cell holds more, each inside one Morton cell (its keys share the prefix
    /// of a level, so that a box is compact), and merged so that two neighbouring boxes of
    /// one parent could not have been one.
    /// Work items dealt to fewer jobs (consecutive items sharing one scratch) give the same
    /// bits as one job per item.
    #[test]
    fn fewer_jobs_than_work_items_give_the_same_bits() {
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 40) as Real / (1u64 << 24) as Real
        };
        let targets: Vec<Vec3> = (0..3000).map(|_| Vec3::new(next(), next(), next())).collect();
        let mut v = VortexParticles::new();
        for t in targets.iter().step_by(7) {
            v.push(*t, Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5));
        }
        let run = |max_jobs: usize| {
            // Boxes of 16, items of 128 targets: 24 items.
            let mut sum = LocalExpansionSummation::new(0.6, 16).unwrap();
            sum.max_jobs = max_jobs;
            let mut out = vec![Vec3::zeros(); targets.len()];
            sum.velocities(&v, &targets, 0.01, &mut out);
            out
        };
        let one_per_item = run(MAX_SCRATCH);
        assert!(one_per_item.iter().all(|u| u.norm() > 0.0));
        for jobs in [1, 5] {
            assert_eq!(run(jobs), one_per_item, "{jobs} jobs");
        }
    }

    #[test]
    fn octree_boxes_cover_the_targets_compactly_with_at_most_max() {
        let mut targets = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                for k in 0..20 {
                    targets.push(Vec3::new(i as Real, j as Real, (k * k) as Real * 0.05));
                }
            }
        }
        // Ten copies of one point: a finest cell fuller than `max`.
        targets.extend(std::iter::repeat_n(Vec3::new(3.0, 3.0, 3.0), 10));
        let (mut order, mut scratch) = (Vec::new(), Vec::new());
        sort_targets(&targets, &mut order, &mut scratch);
        let max = 8;
        let mut leaves = Vec::new();
        octree_leaves(&order, 0, 30, max, &mut leaves);
        let mut next = 0;
        let mut sizes = Vec::new();
        for &(lo, hi) in &leaves {
            let (lo, hi) = (lo as usize, hi as usize);
            assert_eq!(lo, next, "consecutive");
            assert!(hi > lo, "not empty");
            next = hi;
            sizes.push(hi - lo);
            let keys: Vec<u64> = order[lo..hi].iter().map(|k| k >> 32).collect();
            if hi - lo > max {
                assert!(
                    keys.iter().all(|&k| k == keys[0]),
                    "only a finest cell holds more than max"
                );
            }
            // Compact: the smallest Morton cell holding the box holds at most 8 max targets
            // (a merged box lies in the parent of cells of at most max each).
            let differing = keys.iter().fold(0, |acc, &k| acc | (k ^ keys[0]));
            let level_bits = (64 - differing.leading_zeros()).div_ceil(3) * 3;
            let in_cell = order
                .iter()
                .filter(|&&k| (k >> 32) >> level_bits == keys[0] >> level_bits)
                .count();
            assert!(
                in_cell <= 8 * max || differing == 0,
                "box {lo}..{hi} spans a cell of {in_cell}"
            );
        }
        assert_eq!(next, targets.len(), "covering");
        let mean = targets.len() as f64 / leaves.len() as f64;
        assert!(mean > max as f64 / 2.0, "mean occupancy {mean} of at most {max}");
    }

    /// Without a core, a vortex exactly at a box's centre (a lattice box of 5^3 targets, one
    /// of them the centre) and padding at the origin (a box centred there, 3 vortices padded
    /// to 8) give no NaN, and the velocities match the direct sum.
    #[test]
    fn a_vortex_at_the_box_centre_without_a_core_gives_no_nan() {
        for offset in [0.0 as Real, -0.04] {
            let mut targets = Vec::new();
            for i in 0..5 {
                for j in 0..5 {
                    for k in 0..5 {
                        targets.push(Vec3::new(i as Real, j as Real, k as Real) * 0.02 + Vec3::repeat(offset));
                    }
                }
            }
            let mut v = VortexParticles::new();
            v.push(Vec3::repeat(0.04 + offset), Vec3::new(0.0, 0.0, 1e-3));
            v.push(Vec3::new(0.9, 0.1, 0.2), Vec3::new(1e-3, 0.0, 0.0));
            v.push(Vec3::new(-0.7, 0.3, 0.5), Vec3::new(0.0, 1e-3, 0.0));
            let mut out = vec![Vec3::zeros(); targets.len()];
            let mut exact = out.clone();
            LocalExpansionSummation::default().velocities(&v, &targets, 0.0, &mut out);
            crate::DirectSummation::new().velocities(&v, &targets, 0.0, &mut exact);
            for (a, e) in out.iter().zip(&exact) {
                assert!(a.iter().all(|c| c.is_finite()), "offset {offset}: {a:?}");
                assert!((a - e).norm() <= 2e-3 * e.norm(), "offset {offset}: {a:?} vs {e:?}");
            }
        }
    }

    /// The 45 coefficients of real vortices, rewritten as a polynomial, give the values of
    /// `far_field_at` itself (which the two-level sum's boxes replace by the polynomial).
    #[test]
    fn the_polynomial_of_the_coefficients_gives_the_far_field() {
        let mut v = VortexParticles::new();
        for k in 0..5 {
            let f = k as Real;
            v.push(
                Vec3::new(0.6 + 0.1 * f.sin(), -0.5 + 0.07 * f, 0.4 * f.cos()),
                Vec3::new(f.cos(), (2.0 * f).sin(), 0.3 - 0.1 * f),
            );
        }
        let mut dist2 = vec![0.0; v.arrays().x.len()];
        let k = far_coefficients(v.arrays(), [0.0; 3], 1e-4, 0.0, &mut dist2);
        let p = crate::local_polynomial::LocalPolynomial::from_coefficients(&k);
        for d in [
            [0.0, 0.0, 0.0],
            [0.05, -0.02, 0.03],
            [-0.04, 0.06, -0.01],
            [0.02, 0.02, -0.07],
        ] {
            let (want, got) = (far_field_at(&k, d), p.at(d));
            let scale = want.iter().map(|c| c.abs()).sum::<Real>();
            for i in 0..3 {
                assert!((got[i] - want[i]).abs() <= 1e-5 * scale, "{d:?}: {got:?} vs {want:?}");
            }
        }
    }

    /// A vortex inside the near radius gets no far-field weight, and every vortex's distance
    /// is reported.
    #[test]
    fn near_vortices_are_left_out_of_the_coefficients() {
        let mut v = VortexParticles::new();
        v.push(Vec3::new(0.1, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.0));
        let mut dist2 = vec![-1.0; LANES];
        let k = far_coefficients(v.arrays(), [0.0; 3], 1e-4, 0.02, &mut dist2);
        assert!(k.iter().all(|&c| c == 0.0), "{k:?}");
        assert!((dist2[0] - 0.01).abs() < 1e-7);
        assert!(dist2[1..].iter().all(|&d| d == 0.0), "the padding sits at the origin");
    }
}
