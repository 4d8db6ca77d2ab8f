//! Neighbour search: for every fluid particle its fluid neighbours and its boundary
//! neighbours closer than the support radius `h` (a pair at exactly `h`, where W = 0, is left out), as CSR pair lists with the kernel value and
//! gradient of every pair cached (`docs/architecture.md` section 3: the cache is the single largest lever, since
//! DFSPH reads the gradients a dozen times per step).
//!
//! Built in parallel without locks over fixed chunks of particles; each particle's list is in
//! the fixed order of [`UniformGrid::for_each_candidate`], so the result is the same for any
//! thread count. The queries are taken in waves of consecutive chunks, each chunk's particles
//! in the order of their cells, so that the particles of one cell share one gather of their
//! candidates, and the distance test runs eight candidates at a time ([`crate::candidates`]).

use crate::candidates::{CandidateBlock, select_within};
use crate::grid::UniformGrid;
use crate::kernel::{CubicSpline, DisplacementBlock, KERNEL_BLOCK};
use crate::real::{Real, Vec3};
use crate::simd::Avx2;
use rayon::prelude::*;

/// Particles per work chunk of the build.
const CHUNK: usize = 256;

/// Chunks per wave of the build: pass 1, the offsets and pass 2 run wave by wave, so that
/// pass 1's found lists (4 bytes per pair) exist for one wave of 4 096 particles at a time,
/// not for the whole fluid (about 150 bytes per fluid particle when they did). Measured on
/// `dam-break-cube` (`docs/architecture.md` section 3): waves of 8 chunks made the neighbour
/// phase about 4 % slower (the threads wait at the end of each wave's passes), waves of 16
/// and 64 within 1 % of the whole-fluid build.
const WAVE_CHUNKS: usize = 16;

/// CSR neighbour lists with cached kernel values and gradients.
///
/// For particle `i`, the pairs are `offsets[i]..offsets[i + 1]`; pair `k` has neighbour
/// `indices[k]` and `gradients[k] = grad_i W(x_i - x_j)`, and in the boundary list
/// `kernel[k] = W(x_i - x_j)`.
#[derive(Clone, Debug, Default)]
pub struct PairList {
    /// `offsets[i]..offsets[i + 1]` are particle `i`'s pairs; length `n + 1`.
    pub offsets: Vec<u32>,
    /// The neighbour of each pair.
    pub indices: Vec<u32>,
    /// `W_ib` of each pair of the boundary list (the Akinci density reads them every step).
    /// Empty for the fluid list: its `W_ij` enter the step through `kernel_sums` only, and
    /// the few passes that weight single pairs by `W_ij` (smoothing) evaluate the kernel
    /// from the distance, which saves 4 bytes per pair (about 120 bytes per fluid particle).
    pub kernel: Vec<Real>,
    /// `grad_i W_ij` of each pair.
    pub gradients: Vec<Vec3>,
    /// `sum_j W_ij` over each particle's pairs, in list order (1/m^3): summed while the
    /// kernel values are cached, so that the summation density needs no pass of its own.
    pub kernel_sums: Vec<Real>,
}

impl PairList {
    /// Particle `i`'s pair range.
    #[inline]
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i] as usize..self.offsets[i + 1] as usize
    }

    /// Particle `i`'s neighbours.
    #[inline]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.indices[self.range(i)]
    }

    /// Particle `i`'s neighbour count.
    #[inline]
    pub fn count(&self, i: usize) -> usize {
        (self.offsets[i + 1] - self.offsets[i]) as usize
    }

    /// The total number of pairs.
    #[inline]
    pub fn num_pairs(&self) -> usize {
        self.indices.len()
    }

    /// The number of particles the lists are for.
    #[inline]
    pub fn num_particles(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
}

/// The lists that pass 1 of the build found for one chunk, which pass 2 copies into place.
#[derive(Clone, Debug, Default)]
struct ChunkScratch {
    /// The chunk's runs of consecutive particles in one cell, in the order of their cells:
    /// `cell key << 32 | first index`.
    walk: Vec<u64>,
    /// The lists, in the order of `walk`.
    found: Vec<u32>,
    /// Where particle `lo + k`'s list starts in `found` (`lo` the chunk's first particle).
    start: Vec<u32>,
    /// The length of particle `lo + k`'s list.
    count: Vec<u32>,
}

/// The candidate buffers of one chunk of a wave in pass 1 (reused from wave to wave).
#[derive(Clone, Debug, Default)]
struct SearchScratch {
    candidates: CandidateBlock,
    selected: Vec<u32>,
}

/// The neighbour structure of the simulation: fluid-fluid and fluid-boundary pair lists.
#[derive(Clone, Debug, Default)]
pub struct Neighborhood {
    /// Fluid neighbours of each fluid particle (self excluded).
    pub fluid: PairList,
    /// Boundary neighbours of each fluid particle.
    pub boundary: PairList,
    fluid_grid: UniformGrid,
    boundary_grid: UniformGrid,
    boundary_grid_points: usize,
    boundary_grid_valid: bool,
    scratch: Vec<ChunkScratch>,
    search: Vec<SearchScratch>,
    /// How many times [`update`](Self::update) has run.
    generation: u64,
}

impl Neighborhood {
    /// An empty structure.
    pub fn new() -> Self {
        Self::default()
    }

    /// The grid of the fluid particles of the last update.
    pub fn fluid_grid(&self) -> &UniformGrid {
        &self.fluid_grid
    }

    /// How many times the lists were rebuilt ([`update`](Self::update) counts one each time):
    /// a plugin that caches per-particle sums of the lists keys them on this, so that lists
    /// rebuilt for the same particle count are not mistaken for the ones it measured.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Marks the boundary grid stale (after boundary particles moved or were added).
    pub fn invalidate_boundary(&mut self) {
        self.boundary_grid_valid = false;
    }

    /// Rebuilds both pair lists for the given positions. The boundary grid is rebuilt only
    /// when it was invalidated or the boundary's size changed.
    pub fn update(&mut self, fluid: &[Vec3], boundary: &[Vec3], kernel: &CubicSpline) {
        self.generation = self.generation.wrapping_add(1);
        let h = kernel.support_radius();
        if !self.boundary_grid_valid || self.boundary_grid_points != boundary.len() {
            self.boundary_grid.build(boundary, h);
            self.boundary_grid_points = boundary.len();
            self.boundary_grid_valid = true;
            // The fluid grid shares these cells and mostly stays within them.
            self.fluid_grid.reserve_cells(self.boundary_grid.cell_count());
        }
        // The fluid grid shares the boundary grid's cells (when the boundary's cells are h
        // wide): consecutive particles of one fluid cell then share one gather of boundary
        // candidates too.
        let anchor = (!boundary.is_empty()).then(|| (self.boundary_grid.origin(), self.boundary_grid.cell_size()));
        self.fluid_grid.build_anchored(fluid, h, anchor);
        let wave = fluid.len().div_ceil(CHUNK).min(WAVE_CHUNKS);
        if self.scratch.len() < wave {
            self.scratch.resize_with(wave, ChunkScratch::default);
        }
        if self.search.len() < wave {
            self.search.resize_with(wave, SearchScratch::default);
        }
        let keys = self.fluid_grid.point_keys();
        build_pairs(
            &mut self.fluid,
            &self.fluid_grid,
            fluid,
            keys,
            fluid,
            true,
            kernel,
            &mut self.scratch[..wave],
            &mut self.search[..wave],
        );
        build_pairs(
            &mut self.boundary,
            &self.boundary_grid,
            fluid,
            keys,
            boundary,
            false,
            kernel,
            &mut self.scratch[..wave],
            &mut self.search[..wave],
        );
    }
}

/// Pair lists from each `query` point to the `points` (indexed by `grid`) within `h`.
///
/// The queries are taken in waves of [`WAVE_CHUNKS`] chunks of [`CHUNK`] consecutive
/// particles, so that pass 1's buffers hold one wave's lists, whatever the particle count.
/// Pass 1 walks each chunk's particles in the order of their cells (`query_keys`, the fluid
/// grid's cell keys), so that the particles of one cell share one gather of candidates however
/// far they have moved since the last reorder; then the wave's offsets are summed, and pass 2
/// writes each particle's list into the CSR arrays in particle order and caches W and grad W.
/// Each list is in the fixed candidate order of its cell, so the result does not depend on
/// the walk or on the thread count.
#[allow(clippy::too_many_arguments)]
fn build_pairs(
    out: &mut PairList,
    grid: &UniformGrid,
    query: &[Vec3],
    query_keys: &[u32],
    points: &[Vec3],
    exclude_self: bool,
    kernel: &CubicSpline,
    scratch: &mut [ChunkScratch],
    search: &mut [SearchScratch],
) {
    let n = query.len();
    debug_assert_eq!(query_keys.len(), n);
    let h = kernel.support_radius();
    let h2 = h * h;
    let avx2 = Avx2::detect();
    // Only the boundary list keeps its kernel values (`PairList::kernel`).
    let store_kernel = !exclude_self;
    out.offsets.resize(n + 1, 0);
    out.offsets[0] = 0;
    out.kernel_sums.resize(n, 0.0);
    let chunks = n.div_ceil(CHUNK);
    let mut first_chunk = 0;
    while first_chunk < chunks {
        let wave = first_chunk..(first_chunk + WAVE_CHUNKS).min(chunks);
        let ws = &mut scratch[..wave.len()];

        // Pass 1: candidate gather (once per cell of a chunk) and distance test.
        ws.par_iter_mut()
            .zip(search.par_iter_mut())
            .enumerate()
            .for_each(|(k, (s, q))| {
                let lo = (wave.start + k) * CHUNK;
                let hi = (lo + CHUNK).min(n);
                find_chunk(s, q, lo..hi, grid, query, query_keys, points, exclude_self, h2, avx2);
            });

        // The wave's offsets: sequential (cheap next to the passes).
        let lo = wave.start * CHUNK;
        let hi = (wave.end * CHUNK).min(n);
        let mut running = out.offsets[lo];
        for (k, s) in ws.iter().enumerate() {
            let first = (wave.start + k) * CHUNK;
            for (m, &count) in s.count.iter().enumerate() {
                running += count;
                out.offsets[first + m + 1] = running;
            }
        }
        let total = running as usize;
        grow_pairs(out, total, n, hi, exclude_self);
        let base = out.offsets[lo] as usize;
        // Grown only past the last build's length (whose pairs pass 2 overwrites), so that the
        // arrays are not zero-filled wave by wave; cut to the count after the last wave.
        if total > out.indices.len() {
            out.indices.resize(total, 0);
            out.gradients.resize(total, Vec3::zeros());
        }
        if store_kernel && total > out.kernel.len() {
            out.kernel.resize(total, 0.0);
        }

        // Pass 2: copy into place and cache W and grad W, in particle chunks (disjoint ranges).
        // The slices are split per chunk without allocating, by recursing through rayon::join.
        let job = FillJob {
            scratch: ws,
            first_chunk: wave.start,
            offsets: &out.offsets,
            query,
            points,
            kernel,
            avx2,
            n,
            store_kernel,
        };
        job.fill(
            wave.clone(),
            ChunkOutput {
                idx: &mut out.indices[base..total],
                w: if store_kernel {
                    &mut out.kernel[base..total]
                } else {
                    &mut []
                },
                g: &mut out.gradients[base..total],
                sums: &mut out.kernel_sums[lo..hi],
            },
        );
        first_chunk = wave.end;
    }
    out.indices.truncate(out.offsets[n] as usize);
    out.kernel
        .truncate(if store_kernel { out.offsets[n] as usize } else { 0 });
    out.gradients.truncate(out.offsets[n] as usize);
}

/// Reserves room for `total` pairs once the particles below `done` (of `n`) have their lists,
/// with headroom, so that the pair count's ups and downs do not reallocate every step (the
/// step allocates nothing once warmed up). When a wave needs more than the capacity, the room
/// is estimated for all `n` particles at the waves' rate so far (at most twice the last
/// build's count), and always at least `total`, plus a quarter for fluid pairs,
/// whose count hardly changes, or the whole count again (and at least 8 per particle) for
/// boundary pairs, which grow steadily as the fluid spreads over the walls (a dam break's
/// grow about threefold); so they reallocate only a logarithmic number of times in a run.
fn grow_pairs(out: &mut PairList, total: usize, n: usize, done: usize, exclude_self: bool) {
    if total <= out.indices.capacity() {
        return;
    }
    let extrapolated = (total as f64 * n as f64 / done.max(1) as f64).ceil() as usize;
    // At most twice the last build's count (the arrays' length until this build's end): a
    // first wave in a corner of a tank has denser boundary pairs than the fluid's mean.
    let last = out.indices.len();
    let expected = if last > 0 {
        extrapolated.min(2 * last)
    } else {
        extrapolated
    };
    let extra = if exclude_self {
        expected / 4
    } else {
        expected.max(8 * n)
    } + 1024;
    let want = expected.max(total) + extra;
    out.indices.reserve(want - out.indices.len());
    if !exclude_self {
        out.kernel.reserve(want - out.kernel.len());
    }
    out.gradients.reserve(want - out.gradients.len());
}

/// Pass 1 for the particles `range` (one chunk): their lists into `s.found`, walked in the
/// order of their cells, with each particle's start and length.
#[allow(clippy::too_many_arguments)]
fn find_chunk(
    s: &mut ChunkScratch,
    q: &mut SearchScratch,
    range: std::ops::Range<usize>,
    grid: &UniformGrid,
    query: &[Vec3],
    query_keys: &[u32],
    points: &[Vec3],
    exclude_self: bool,
    h2: Real,
    avx2: Option<Avx2>,
) {
    q.candidates.reserve(1024);
    if q.selected.len() < 1024 {
        q.selected.resize(1024, 0);
    }
    // The chunk's runs of consecutive particles in one cell (after a reorder, one run per
    // cell; particles that have since moved make short runs of their own), sorted by cell.
    let (lo, hi) = (range.start, range.end);
    // Capacity up front (no-ops once there), so that the buffers do not grow once the step is
    // warm: a buffer serves a different chunk in every wave, and the runs multiply as
    // particles move.
    s.walk.clear();
    s.walk.reserve(CHUNK);
    s.walk.extend(
        range
            .clone()
            .filter(|&i| i == lo || query_keys[i] != query_keys[i - 1])
            .map(|i| (u64::from(query_keys[i]) << 32) | i as u64),
    );
    s.walk.sort_unstable();
    s.found.clear();
    s.found.reserve(48 * CHUNK);
    for v in [&mut s.start, &mut s.count] {
        v.clear();
        v.reserve(CHUNK);
        v.resize(range.len(), 0);
    }
    let mut last_cell = [i64::MIN; 3];
    for &w in &s.walk {
        let first = (w & u64::from(u32::MAX)) as usize;
        let key = query_keys[first];
        for i in (first..hi).take_while(|&i| query_keys[i] == key) {
            let xi = query[i];
            let cell = grid.raw_coords(&xi);
            if cell != last_cell {
                last_cell = cell;
                q.candidates.clear();
                grid.for_each_candidate_row(cell, |row| q.candidates.extend_from_row(row, points));
                q.candidates.seal();
                if q.selected.len() < q.candidates.padded_len() {
                    q.selected.resize(q.candidates.padded_len(), 0);
                }
            }
            let own = if exclude_self { i as u32 } else { u32::MAX };
            let count = select_within(&xi, &q.candidates, h2, own, &mut q.selected, avx2);
            s.start[i - lo] = s.found.len() as u32;
            s.count[i - lo] = count as u32;
            s.found.extend_from_slice(&q.selected[..count]);
        }
    }
}

/// The read-only inputs of pass 2 of [`build_pairs`] for one wave.
struct FillJob<'a> {
    /// The wave's chunk buffers, the first for chunk `first_chunk`.
    scratch: &'a [ChunkScratch],
    first_chunk: usize,
    offsets: &'a [u32],
    query: &'a [Vec3],
    points: &'a [Vec3],
    kernel: &'a CubicSpline,
    avx2: Option<Avx2>,
    n: usize,
    /// Whether `W` is written per pair (the boundary list) or only summed (the fluid list).
    store_kernel: bool,
}

/// The part of the CSR arrays that a range of particle chunks owns: its pairs (`idx`, `w`,
/// `g`; `w` empty when the kernel values are not stored) and its particles' kernel sums.
struct ChunkOutput<'a> {
    idx: &'a mut [u32],
    w: &'a mut [Real],
    g: &'a mut [Vec3],
    sums: &'a mut [Real],
}

impl FillJob<'_> {
    /// Fills the pairs and kernel sums of particle chunks `chunks`, whose pairs start at the
    /// beginning of `out`.
    fn fill(&self, chunks: std::ops::Range<usize>, out: ChunkOutput<'_>) {
        let (n, offsets) = (self.n, self.offsets);
        if chunks.len() > 1 {
            let mid = chunks.start + chunks.len() / 2;
            let first = (chunks.start * CHUNK).min(n);
            let base = offsets[first] as usize;
            let split = offsets[(mid * CHUNK).min(n)] as usize - base;
            let (i1, i2) = out.idx.split_at_mut(split);
            let (w1, w2) = out.w.split_at_mut(if self.store_kernel { split } else { 0 });
            let (g1, g2) = out.g.split_at_mut(split);
            let (s1, s2) = out.sums.split_at_mut((mid * CHUNK).min(n) - first);
            rayon::join(
                || {
                    let out = ChunkOutput {
                        idx: i1,
                        w: w1,
                        g: g1,
                        sums: s1,
                    };
                    self.fill(chunks.start..mid, out)
                },
                || {
                    let out = ChunkOutput {
                        idx: i2,
                        w: w2,
                        g: g2,
                        sums: s2,
                    };
                    self.fill(mid..chunks.end, out)
                },
            );
            return;
        }
        let Some(c) = chunks.clone().next() else {
            return;
        };
        let ChunkOutput { idx, w, g, sums } = out;
        let lo = c * CHUNK;
        let base = offsets[lo] as usize;
        let s = &self.scratch[c - self.first_chunk];
        let mut block = DisplacementBlock::default();
        let mut w_block = [0.0 as Real; KERNEL_BLOCK];
        for i in lo..(lo + CHUNK).min(n) {
            let xi = self.query[i];
            let a0 = offsets[i] as usize - base;
            let b = offsets[i + 1] as usize - base;
            let start = s.start[i - lo] as usize;
            idx[a0..b].copy_from_slice(&s.found[start..start + (b - a0)]);
            let mut a = a0;
            // The kernel sum in list order, block by block (the same sum whether or not the
            // values are kept).
            let mut sum: Real = 0.0;
            while a < b {
                let len = (b - a).min(KERNEL_BLOCK);
                for (t, &j) in idx[a..a + len].iter().enumerate() {
                    let d = xi - self.points[j as usize];
                    block.x[t] = d.x;
                    block.y[t] = d.y;
                    block.z[t] = d.z;
                }
                let w_out = if self.store_kernel {
                    &mut w[a..a + len]
                } else {
                    &mut w_block[..len]
                };
                self.kernel
                    .w_and_grad_block(&block, len, w_out, &mut g[a..a + len], self.avx2);
                for &wk in w_out.iter() {
                    sum += wk;
                }
                a += len;
            }
            sums[i - lo] = sum;
        }
    }
}

/// The brute-force O(N^2) oracle: for each query point, the indices of `points` within `h`
/// (distance `< h`: the kernel and its gradient vanish at `h`, so a pair at exactly `h`
/// carries nothing), ascending, excluding the query itself when `exclude_self`.
pub fn brute_force_neighbors(query: &[Vec3], points: &[Vec3], h: Real, exclude_self: bool) -> Vec<Vec<u32>> {
    let h2 = h * h;
    query
        .iter()
        .enumerate()
        .map(|(i, xi)| {
            points
                .iter()
                .enumerate()
                .filter(|&(j, xj)| {
                    !(exclude_self && i == j) && {
                        let d = xi - xj;
                        d.x * d.x + d.y * d.y + d.z * d.z < h2
                    }
                })
                .map(|(j, _)| j as u32)
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn sorted_lists(p: &PairList) -> Vec<Vec<u32>> {
        (0..p.num_particles())
            .map(|i| {
                let mut v = p.neighbors(i).to_vec();
                v.sort_unstable();
                v
            })
            .collect()
    }

    fn check(fluid: &[Vec3], boundary: &[Vec3], h: Real) {
        let kernel = CubicSpline::new(h);
        let mut nb = Neighborhood::new();
        nb.update(fluid, boundary, &kernel);
        assert_eq!(sorted_lists(&nb.fluid), brute_force_neighbors(fluid, fluid, h, true));
        assert_eq!(
            sorted_lists(&nb.boundary),
            brute_force_neighbors(fluid, boundary, h, false)
        );
        // Cached kernel data matches a direct evaluation.
        for i in 0..fluid.len() {
            for k in nb.fluid.range(i) {
                let j = nb.fluid.indices[k] as usize;
                let x = fluid[i] - fluid[j];
                assert_eq!(nb.fluid.gradients[k], kernel.grad(&x));
            }
        }
        // The kernel sums are the lists' sums, in list order, for both lists (the fluid
        // list's values evaluated here, the boundary list's cached).
        for (list, points, cached) in [(&nb.fluid, fluid, false), (&nb.boundary, boundary, true)] {
            assert_eq!(list.kernel_sums.len(), fluid.len());
            for i in 0..fluid.len() {
                let mut sum: Real = 0.0;
                for k in list.range(i) {
                    let w = kernel.w(&(fluid[i] - points[list.indices[k] as usize]));
                    if cached {
                        assert_eq!(list.kernel[k], w);
                    }
                    sum += w;
                }
                assert_eq!(list.kernel_sums[i], sum);
            }
        }
    }

    #[test]
    fn matches_brute_force_on_random_points() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut pts = |n: usize, s: Real| -> Vec<Vec3> {
            (0..n)
                .map(|_| {
                    Vec3::new(
                        rng.random::<Real>() * s,
                        rng.random::<Real>() * s * 0.5,
                        rng.random::<Real>() * s,
                    )
                })
                .collect()
        };
        let fluid = pts(3000, 1.0);
        let boundary = pts(1500, 1.2);
        check(&fluid, &boundary, 0.08);
    }

    #[test]
    fn matches_brute_force_on_a_lattice_with_points_on_cell_faces_and_at_distance_h() {
        // Spacing h / 2 exactly (a power of two): many pairs sit at exactly distance h, and
        // many points lie exactly on cell faces of the grid (cells are h wide from the min).
        let h: Real = 0.125;
        let d = h / 2.0;
        let mut fluid = Vec::new();
        for i in 0..12 {
            for j in 0..10 {
                for k in 0..9 {
                    fluid.push(Vec3::new(i as Real * d, j as Real * d, k as Real * d));
                }
            }
        }
        let boundary: Vec<Vec3> = (0..14)
            .flat_map(|i| (0..14).map(move |k| Vec3::new(i as Real * d - d, -d, k as Real * d - d)))
            .collect();
        check(&fluid, &boundary, h);
        // Pairs at exactly h are excluded, as by the oracle: W and grad W vanish there.
        let kernel = CubicSpline::new(h);
        let mut nb = Neighborhood::new();
        nb.update(&fluid, &boundary, &kernel);
        // Particle 0 sits at the origin; particle 180 at (2d, 0, 0), exactly h away.
        assert!(!nb.fluid.neighbors(0).contains(&180));
        assert!(nb.fluid.neighbors(0).contains(&90), "(d, 0, 0) is a neighbour");
        assert!(nb.fluid.kernel.is_empty(), "the fluid list keeps no kernel values");
        assert_eq!(nb.boundary.kernel.len(), nb.boundary.num_pairs());
    }

    /// One structure rebuilt at sizes of one wave, several waves, partial chunks and none
    /// (the lists of a rebuild are those of a fresh build and of the brute force; the fluid
    /// list keeps no kernel values), including a query far outside the boundary's grid.
    #[test]
    fn rebuilds_across_waves_match_fresh_builds_and_brute_force() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let boundary: Vec<Vec3> = (0..1500)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random::<Real>() * 0.05))
            .collect();
        let kernel = CubicSpline::new(0.08);
        let h = kernel.support_radius();
        let mut reused = Neighborhood::new();
        for n in [9000, 4097, 20_000, 0, 1, 255, 4096, 12_345, 300, 8193] {
            let mut fluid: Vec<Vec3> = (0..n)
                .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
                .collect();
            if let Some(p) = fluid.get_mut(n / 2) {
                *p = Vec3::new(5.0, -3.0, 2.0);
            }
            reused.update(&fluid, &boundary, &kernel);
            let mut fresh = Neighborhood::new();
            fresh.update(&fluid, &boundary, &kernel);
            for (a, b) in [(&reused.fluid, &fresh.fluid), (&reused.boundary, &fresh.boundary)] {
                assert_eq!(a.offsets, b.offsets, "n = {n}");
                assert_eq!(a.indices, b.indices, "n = {n}");
                assert_eq!(a.gradients, b.gradients, "n = {n}");
                assert_eq!(a.kernel, b.kernel, "n = {n}");
                assert_eq!(a.kernel_sums, b.kernel_sums, "n = {n}");
            }
            assert!(reused.fluid.kernel.is_empty());
            assert_eq!(reused.boundary.kernel.len(), reused.boundary.num_pairs());
            assert_eq!(reused.fluid.num_particles(), n);
            if n <= 4097 {
                assert_eq!(
                    sorted_lists(&reused.fluid),
                    brute_force_neighbors(&fluid, &fluid, h, true)
                );
                assert_eq!(
                    sorted_lists(&reused.boundary),
                    brute_force_neighbors(&fluid, &boundary, h, false)
                );
            }
        }
    }

    #[test]
    fn same_lists_for_any_thread_count() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let fluid: Vec<Vec3> = (0..5000)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
            .collect();
        let kernel = CubicSpline::new(0.07);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut nb = Neighborhood::new();
                nb.update(&fluid, &[], &kernel);
                nb.fluid
            })
        };
        let a = run(1);
        let b = run(3);
        assert_eq!(a.offsets, b.offsets);
        assert_eq!(a.indices, b.indices);
        assert_eq!(a.gradients, b.gradients);
    }
}
