//! The cluster strengths of MCVSPH's vortex particles (`docs/methods.md` section 10.3, the
//! option `sampling.strength: "cluster"`): every fluid particle gives its vorticity loss to
//! the sample nearest to it, so that each vortex particle carries the loss of its own cell of
//! the Voronoi partition the samples make, `s_k = c sum_{j in C_k} V_j loss_j`.
//!
//! Ye et al.'s estimator (Eqs. (24), (27), (28)) gives each of `N` samples the strength
//! `c V0 (N_f / N) omega_hat_k`, with `omega_hat_k` the loss smoothed over the sample's kernel
//! support (about 30 particles). At 1 % samples a vortex particle stands for about 100
//! particles' volume, so its strength is the local loss at the kernel's scale, noise included,
//! scaled up a hundredfold: the estimator is unbiased over the draws of the subset, but its
//! variance is that of the loss's small-scale noise. Summing each cell instead counts every
//! particle's loss exactly once (the total strength is `c sum_j V_j loss_j` for every
//! subset), so the noise cancels inside a cell as it does in the full Biot-Savart sum. The
//! price is a short-range bias: a cell's vorticity sits at its sample, which is what the core
//! radius of a cell-sized blob stands for, and next to a free surface or a wall the nearest
//! sample lies on average farther inside, so the vorticity moves inward by up to a cell's
//! size (`docs/methods.md` section 10.3).
//!
//! The nearest sample is found on a uniform grid over the samples with cells about the mean
//! sample spacing in the fluid (the cube root of `V0 N_f / N`; coarser where the fluid's box
//! would need more than 8 cells per sample or 128 per axis): each cell holding fluid lists the
//! samples that can be nearest to one of its points (found by searching up to three rings of
//! cells outwards from its centre, or among all samples for a cell farther from every sample,
//! such as a splash's), and each particle takes the nearest of its cell's list; ties go to the
//! lower sample index. The buffers are reserved for the cells a spreading fluid needs, so a
//! warm step allocates nothing. The assignment is parallel and per particle, the sums run
//! over each cell's members in particle order: the result is the same for any thread count.

use rayon::prelude::*;
use sph_core::grid::counting_sort;
use sph_core::{Fluid, Real, Vec3};

/// The most grid cells along one axis of the sample grid: a fluid spread far beyond its
/// sample spacing (a splash) gets coarser cells, not a grid of millions of empty cells.
const MAX_CELLS_PER_AXIS: usize = 128;

/// At most about this many grid cells per sample over the fluid's bounding box.
const CELLS_PER_SAMPLE: Real = 8.0;

/// `v.resize(len, fill)`, reserving twice the length when it grows past the capacity, so
/// that buffers following a spreading fluid reallocate a logarithmic number of times.
fn resize_with_headroom<T: Clone>(v: &mut Vec<T>, len: usize, fill: T) {
    if len > v.capacity() {
        v.reserve(2 * len - v.len());
    }
    v.resize(len, fill);
}

/// Rings of cells searched around a cell before its candidates are taken from every sample
/// instead (a cell far from all samples would otherwise visit `O(r^4)` cells).
const RING_LIMIT: usize = 3;

/// The nearest-sample partition of the fluid and the cells' loss sums, with reusable buffers
/// (no allocation once they have grown to the particle and sample counts).
#[derive(Clone, Debug, Default)]
pub struct NearestSampleCells {
    /// Grid origin (m) and cell size (m).
    origin: Vec3,
    cell_m: Real,
    dims: [usize; 3],
    /// The samples' positions in the order given (m).
    sample_positions: Vec<Vec3>,
    /// CSR of the samples by grid cell: `cell_start[c]..cell_start[c + 1]` into `cell_samples`.
    cell_start: Vec<u32>,
    cell_samples: Vec<u32>,
    /// Each fluid particle's grid cell.
    particle_cell: Vec<u32>,
    /// Per grid cell, its slot among the cells holding fluid (`u32::MAX`: none).
    cell_slot: Vec<u32>,
    /// The cells holding fluid, in the order of their first particle.
    slot_cells: Vec<u32>,
    /// Per slot, `candidate_stride` entries: the samples that can be nearest to some point of
    /// the cell, by increasing distance from the cell's centre (m), with that distance; the
    /// first `candidate_count[slot]` are set.
    candidate_stride: usize,
    candidate_count: Vec<u32>,
    candidates: Vec<(Real, u32)>,
    /// Per slot, the cell's centre (m).
    slot_centres: Vec<Vec3>,
    /// Each sample's grid cell (the keys of the samples' counting sort).
    sample_cells: Vec<u32>,
    /// The sample nearest to each fluid particle (index into the samples).
    nearest: Vec<u32>,
    /// CSR of the fluid particles by nearest sample, in particle order.
    member_start: Vec<u32>,
    members: Vec<u32>,
}

impl NearestSampleCells {
    /// Empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Assigns every fluid particle (positions `positions`) to its nearest sample among
    /// `samples` (indices into `positions`); with no sample there is nothing to assign.
    ///
    /// `mean_cell_volume_m3` is the fluid's volume per sample (`V0 N_f / N`); the sample
    /// grid's cells are about its cube root, so that a splash far from the bulk coarsens the
    /// grid no more than `MAX_CELLS_PER_AXIS` requires.
    pub fn assign(&mut self, positions: &[Vec3], samples: &[u32], mean_cell_volume_m3: Real) {
        let n = positions.len();
        self.nearest.resize(n, 0);
        if samples.is_empty() || n == 0 {
            self.member_start.clear();
            self.member_start.push(0);
            self.members.clear();
            return;
        }
        self.sample_positions.clear();
        self.sample_positions
            .extend(samples.iter().map(|&k| positions[k as usize]));
        self.build_grid(positions, mean_cell_volume_m3);
        self.find_candidates(positions);
        // Each particle: the nearest of its cell's candidates (ties to the lower index).
        let mut nearest = std::mem::take(&mut self.nearest);
        let grid = &*self;
        nearest
            .par_iter_mut()
            .zip(positions.par_iter().zip(grid.particle_cell.par_iter()))
            .for_each(|(q, (x, &cell))| {
                let slot = grid.cell_slot[cell as usize] as usize;
                let first = slot * grid.candidate_stride;
                let range = first..first + grid.candidate_count[slot] as usize;
                // A candidate `rho` from the centre is at least `rho - |x - centre|` from `x`:
                // by increasing `rho`, stop once that bound exceeds the best distance.
                let offset = (x - grid.slot_centres[slot]).norm();
                let mut best = (Real::INFINITY, u32::MAX);
                for &(rho, c) in &grid.candidates[range] {
                    let bound = rho - offset;
                    if bound > 0.0 && bound * bound > best.0 {
                        break;
                    }
                    let d = (x - grid.sample_positions[c as usize]).norm_squared();
                    if d < best.0 || (d == best.0 && c < best.1) {
                        best = (d, c);
                    }
                }
                // No candidate closer than infinity only for a non-finite position, which stops
                // the run anyway: any valid sample keeps the sums in bounds.
                *q = if best.1 == u32::MAX { 0 } else { best.1 };
            });
        self.nearest = nearest;
        // Members by sample, in particle order.
        counting_sort(&self.nearest, samples.len(), &mut self.member_start, &mut self.members);
    }

    /// The cells holding fluid and, for each, the samples that can be nearest to one of its
    /// points: with `D` the distance from the cell's centre to its nearest sample and `g` the
    /// cell's diagonal, a point `x` of the cell has a sample within `D + g / 2`, so its nearest
    /// sample lies within `D + g` of the centre. Parallel over the cells, each into its own
    /// fixed-size part of the buffer, so the lists do not depend on the thread count.
    fn find_candidates(&mut self, positions: &[Vec3]) {
        let mut particle_cell = std::mem::take(&mut self.particle_cell);
        particle_cell.resize(positions.len(), 0);
        let grid = &*self;
        particle_cell
            .par_iter_mut()
            .zip(positions.par_iter())
            .for_each(|(c, x)| *c = grid.cell_index(grid.cell_of(x)) as u32);
        self.particle_cell = particle_cell;
        let cells = self.dims.iter().product::<usize>();
        self.cell_slot.clear();
        resize_with_headroom(&mut self.cell_slot, cells, u32::MAX);
        self.slot_cells.clear();
        if self.slot_cells.capacity() < cells {
            self.slot_cells.reserve(2 * cells);
        }
        for &c in &self.particle_cell {
            let slot = &mut self.cell_slot[c as usize];
            if *slot == u32::MAX {
                *slot = self.slot_cells.len() as u32;
                self.slot_cells.push(c);
            }
        }
        let diagonal = self.cell_m * (3.0 as Real).sqrt();
        let slots = self.slot_cells.len();
        // Each slot fills its own `stride` entries in parallel; a slot that needs more makes
        // the whole pass run again with room for it (rare: the stride only grows).
        loop {
            let stride = self.candidate_stride.max(16);
            resize_with_headroom(&mut self.candidates, slots * stride, (0.0, 0));
            resize_with_headroom(&mut self.candidate_count, slots, 0);
            resize_with_headroom(&mut self.slot_centres, slots, Vec3::zeros());
            let (dims, cell_m, origin) = (self.dims, self.cell_m, self.origin);
            let (cell_start, cell_samples, sample_positions) =
                (&self.cell_start, &self.cell_samples, &self.sample_positions);
            let needed = self
                .candidates
                .par_chunks_mut(stride)
                .zip(self.candidate_count.par_iter_mut())
                .zip(self.slot_centres.par_iter_mut())
                .zip(self.slot_cells.par_iter())
                .map(|(((out, count), centre_out), &c)| {
                    let c = c as usize;
                    let home = [c % dims[0], (c / dims[0]) % dims[1], c / (dims[0] * dims[1])];
                    let centre = origin
                        + Vec3::new(home[0] as Real + 0.5, home[1] as Real + 0.5, home[2] as Real + 0.5) * cell_m;
                    *centre_out = centre;
                    // One sweep of rings: the nearest sample so far bounds the reach
                    // `D + diagonal`, which only shrinks; a cell on ring r is at least
                    // (r - 1/2) cells from the centre.
                    // The nearest distance so far (squared) and the entries pushed.
                    let (mut best2, mut pushed) = (Real::INFINITY, 0usize);
                    let visit = |q: u32, best2: &mut Real, pushed: &mut usize, out: &mut [(Real, u32)]| {
                        let rho2 = (centre - sample_positions[q as usize]).norm_squared();
                        *best2 = best2.min(rho2);
                        let reach = best2.sqrt() + diagonal;
                        if rho2 <= reach * reach {
                            if *pushed < out.len() {
                                out[*pushed] = (rho2.sqrt(), q);
                            }
                            *pushed += 1;
                        }
                    };
                    // Done once the next ring is beyond the reach (checked for the ring after
                    // the last one searched too).
                    let beyond = |r: usize, best2: Real| (r as Real - 0.5).max(0.0) * cell_m > best2.sqrt() + diagonal;
                    let mut finished = false;
                    for r in 0..=RING_LIMIT {
                        if beyond(r, best2) {
                            finished = true;
                            break;
                        }
                        Self::for_each_in_ring(&dims, cell_start, cell_samples, home, r, |q| {
                            visit(q, &mut best2, &mut pushed, out)
                        });
                    }
                    finished = finished || beyond(RING_LIMIT + 1, best2);
                    if !finished {
                        // Far from every sample (a splash): every sample, once each.
                        (best2, pushed) = (Real::INFINITY, 0);
                        for q in 0..sample_positions.len() as u32 {
                            visit(q, &mut best2, &mut pushed, out);
                        }
                    }
                    if pushed > out.len() {
                        return pushed;
                    }
                    // Keep those within the final reach, by increasing distance.
                    let reach = best2.sqrt() + diagonal;
                    let mut kept = 0;
                    for k in 0..pushed {
                        if out[k].0 <= reach {
                            out[kept] = out[k];
                            kept += 1;
                        }
                    }
                    out[..kept].sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    *count = kept as u32;
                    0
                })
                .max()
                .unwrap_or(0);
            if needed == 0 {
                self.candidate_stride = stride;
                break;
            }
            self.candidate_stride = needed.next_power_of_two();
        }
    }

    /// Calls `f` with every sample of the cells at Chebyshev distance `r` from `home`.
    fn for_each_in_ring(
        dims: &[usize; 3],
        cell_start: &[u32],
        cell_samples: &[u32],
        home: [usize; 3],
        r: usize,
        mut f: impl FnMut(u32),
    ) {
        let ri = r as i64;
        let range = |a: usize| {
            let c = home[a] as i64;
            ((c - ri).max(0) as usize)..=((c + ri).min(dims[a] as i64 - 1) as usize)
        };
        for cz in range(2) {
            for cy in range(1) {
                for cx in range(0) {
                    let on_ring = [cx, cy, cz].iter().zip(home).any(|(&c, h)| c.abs_diff(h) == r);
                    if !on_ring {
                        continue;
                    }
                    let c = (cz * dims[1] + cy) * dims[0] + cx;
                    for &q in &cell_samples[cell_start[c] as usize..cell_start[c + 1] as usize] {
                        f(q);
                    }
                }
            }
        }
    }

    /// The sample each fluid particle was assigned to (index into the samples) by the last
    /// [`assign`](Self::assign).
    pub fn nearest(&self) -> &[u32] {
        &self.nearest
    }

    /// `out[k] = coefficient sum_{j in C_k} (m / rho_j) loss_j` for every sample `k` of the last
    /// [`assign`](Self::assign) (m^3/s); `loss` has one value per fluid particle (1/s).
    pub fn cell_strengths(&self, fluid: &Fluid, loss: &[Vec3], coefficient: Real, out: &mut Vec<Vec3>) {
        let count = self.member_start.len().saturating_sub(1);
        out.resize(count, Vec3::zeros());
        let vol = &fluid.volumes;
        out.par_iter_mut().enumerate().for_each(|(q, s)| {
            let (lo, hi) = (self.member_start[q] as usize, self.member_start[q + 1] as usize);
            let mut sum = Vec3::zeros();
            for &j in &self.members[lo..hi] {
                let j = j as usize;
                sum += loss[j] * vol[j];
            }
            *s = sum * coefficient;
        });
    }

    /// A grid over the bounding box of the fluid, cells about the mean sample spacing (the
    /// cube root of `mean_cell_volume_m3`, at least the box's longest side over
    /// [`MAX_CELLS_PER_AXIS`]).
    fn build_grid(&mut self, positions: &[Vec3], mean_cell_volume_m3: Real) {
        let (lo, hi) = positions
            .par_iter()
            .fold(
                || (Vec3::repeat(Real::INFINITY), Vec3::repeat(Real::NEG_INFINITY)),
                |(lo, hi), x| (lo.inf(x), hi.sup(x)),
            )
            .reduce(
                || (Vec3::repeat(Real::INFINITY), Vec3::repeat(Real::NEG_INFINITY)),
                |(a, b), (c, d)| (a.inf(&c), b.sup(&d)),
            );
        let extent = (hi - lo).map(|e| e.max(0.0));
        // The samples' mean spacing in the fluid, but no more than
        // `CELLS_PER_SAMPLE` cells per sample over the box: a fluid that spreads or splashes
        // coarsens the grid instead of growing it without bound.
        let count = self.sample_positions.len() as Real;
        let box_volume = extent.iter().map(|e| e.max(1e-6)).product::<Real>();
        let coarsest = (box_volume / (CELLS_PER_SAMPLE * count)).cbrt();
        let spacing = if mean_cell_volume_m3.is_finite() && mean_cell_volume_m3 > 0.0 {
            mean_cell_volume_m3.cbrt().max(coarsest)
        } else {
            (box_volume / count).cbrt()
        };
        let longest = extent.max();
        let cell = spacing.max(longest / MAX_CELLS_PER_AXIS as Real).max(1e-6);
        self.origin = lo;
        self.cell_m = cell;
        self.dims = [0, 1, 2].map(|a| ((extent[a] / cell) as usize + 1).min(MAX_CELLS_PER_AXIS + 1));
        let cells = self.dims.iter().product::<usize>();
        self.cell_start.clear();
        // Room up front for the cells a spreading fluid will need: about CELLS_PER_SAMPLE per
        // sample over the box, twice that for the rounding of each axis (beyond it the buffers
        // grow with headroom).
        let expected = 2 * CELLS_PER_SAMPLE as usize * self.sample_positions.len() + 64;
        for v in [
            &mut self.cell_start,
            &mut self.cell_slot,
            &mut self.slot_cells,
            &mut self.candidate_count,
        ] {
            if v.capacity() < expected {
                v.reserve(expected - v.len());
            }
        }
        if self.candidates.capacity() < 16 * expected {
            self.candidates.reserve(16 * expected - self.candidates.len());
        }
        if self.slot_centres.capacity() < expected {
            self.slot_centres.reserve(expected - self.slot_centres.len());
        }
        // Samples by cell, each cell's by increasing index.
        self.sample_cells.clear();
        for x in &self.sample_positions {
            self.sample_cells.push(self.cell_index(self.cell_of(x)) as u32);
        }
        counting_sort(&self.sample_cells, cells, &mut self.cell_start, &mut self.cell_samples);
    }

    fn cell_of(&self, x: &Vec3) -> [usize; 3] {
        [0, 1, 2].map(|a| {
            let c = ((x[a] - self.origin[a]) / self.cell_m).floor();
            (c.max(0.0) as usize).min(self.dims[a] - 1)
        })
    }

    fn cell_index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn brute_force(positions: &[Vec3], samples: &[u32], x: &Vec3) -> u32 {
        let mut best = (Real::INFINITY, u32::MAX);
        for (q, &k) in samples.iter().enumerate() {
            let d = (x - positions[k as usize]).norm_squared();
            if d < best.0 {
                best = (d, q as u32);
            }
        }
        best.1
    }

    #[test]
    fn every_particle_goes_to_its_nearest_sample() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        // A dense block, a sparse splash far away, and samples only in the block.
        let mut positions: Vec<Vec3> = (0..4000)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
            .collect();
        positions.extend((0..50).map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * 20.0));
        for count in [1usize, 7, 40, 400] {
            let samples: Vec<u32> = (0..count).map(|q| (q * 9) as u32).collect();
            let mut cells = NearestSampleCells::new();
            // The block's volume per sample; the splash makes some cells far from every sample.
            cells.assign(&positions, &samples, 1.0 / count as Real);
            for (i, x) in positions.iter().enumerate() {
                let expected = brute_force(&positions, &samples, x);
                let got = cells.nearest()[i];
                let (de, dg) = (
                    (x - positions[samples[expected as usize] as usize]).norm_squared(),
                    (x - positions[samples[got as usize] as usize]).norm_squared(),
                );
                assert!(
                    dg <= de,
                    "{count} samples, particle {i}: sample {got} at {dg}, nearest {expected} at {de}"
                );
            }
        }
    }

    #[test]
    fn the_cells_partition_the_fluid_and_keep_the_total_loss() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let mut fluid = Fluid::new(0.01, 1000.0);
        for _ in 0..3000 {
            fluid.push(Vec3::new(rng.random(), rng.random(), rng.random()), Vec3::zeros());
        }
        let m = fluid.particle_mass();
        for (rho, vol) in fluid.densities.iter_mut().zip(fluid.volumes.iter_mut()) {
            *rho = 900.0 + 200.0 * rng.random::<Real>();
            // The volumes go with the densities (`compute_densities` keeps them so).
            *vol = m / *rho;
        }
        let loss: Vec<Vec3> = (0..fluid.len())
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5))
            .collect();
        let samples: Vec<u32> = (0..30).map(|q| (q * 97) as u32).collect();
        let mut cells = NearestSampleCells::new();
        // No usable volume: the grid falls back to the box's volume per sample.
        cells.assign(&fluid.positions, &samples, 0.0);
        let mut seen = vec![0u32; fluid.len()];
        for q in 0..samples.len() {
            let (lo, hi) = (cells.member_start[q] as usize, cells.member_start[q + 1] as usize);
            assert!(
                cells.members[lo..hi].windows(2).all(|w| w[0] < w[1]),
                "members in particle order"
            );
            for &j in &cells.members[lo..hi] {
                seen[j as usize] += 1;
                assert_eq!(cells.nearest()[j as usize], q as u32);
            }
        }
        assert!(seen.iter().all(|&s| s == 1), "every particle in exactly one cell");
        let mut strengths = Vec::new();
        cells.cell_strengths(&fluid, &loss, 0.5, &mut strengths);
        let total: Vec3 = strengths.iter().sum();
        let expected: Vec3 = loss
            .iter()
            .zip(&fluid.densities)
            .map(|(l, rho)| l * (0.5 * m / rho))
            .sum();
        assert!(
            (total - expected).norm() <= 1e-4 * expected.norm().max(m),
            "{total:?} vs {expected:?}"
        );
        // Each sample lies in its own cell.
        for (q, &k) in samples.iter().enumerate() {
            assert_eq!(cells.nearest()[k as usize], q as u32);
        }
    }

    #[test]
    fn the_same_cells_for_any_thread_count() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let positions: Vec<Vec3> = (0..20000)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
            .collect();
        let samples: Vec<u32> = (0..200).map(|q| (q * 100) as u32).collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut cells = NearestSampleCells::new();
                cells.assign(&positions, &samples, 1.0 / 200.0);
                (cells.nearest().to_vec(), cells.members.clone())
            })
        };
        assert_eq!(run(1), run(2));
    }
}
