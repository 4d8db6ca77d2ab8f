//! A uniform grid over a point set, built by a counting sort of cell keys.
//!
//! Cells are at least one support radius wide, so all neighbours of a point lie in the 27
//! cells around its own. When the bounding box of the points would need too many cells the
//! cell width grows by an integer factor, which keeps the 27-cell search exact.

use crate::real::{Real, Vec3};
use rayon::prelude::*;

/// The most cells a grid allocates per point (beyond a floor of 2^20 cells).
const MAX_CELLS_PER_POINT: usize = 16;

/// A uniform grid: for each cell, the indices of the points in it (ascending).
#[derive(Clone, Debug, Default)]
pub struct UniformGrid {
    origin: Vec3,
    cell_size: Real,
    inv_cell_size: Real,
    dims: [usize; 3],
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for cell `c`.
    cell_start: Vec<u32>,
    /// Point indices, sorted by cell (stable, so ascending within a cell).
    sorted: Vec<u32>,
    /// The cell of every point.
    keys: Vec<u32>,
}

impl UniformGrid {
    /// Builds the grid over `points` with cells at least `min_cell_size` wide.
    pub fn build(&mut self, points: &[Vec3], min_cell_size: Real) {
        self.build_anchored(points, min_cell_size, None);
    }

    /// Builds the grid with its cell lattice anchored at `anchor` (the origin moves to the
    /// lattice point at or below the points' lower corner), so that two grids with the same
    /// anchor and cell size share their cells. Without an anchor the origin is the lower
    /// corner itself.
    pub fn build_anchored(&mut self, points: &[Vec3], min_cell_size: Real, anchor: Option<(Vec3, Real)>) {
        let n = points.len();
        let (mut lo, hi) = bounds(points);
        if let Some((a, cell)) = anchor
            && cell == min_cell_size
            && cell > 0.0
            && !points.is_empty()
        {
            lo = a + ((lo - a) / cell).map(|c| c.floor()) * cell;
        }
        let extent = hi - lo;
        let max_cells = (MAX_CELLS_PER_POINT * n).max(1 << 20);
        let (cell, dims) = cell_size_for(extent, min_cell_size, max_cells);
        self.origin = lo;
        self.cell_size = cell;
        self.inv_cell_size = 1.0 / cell;
        self.dims = dims;
        let num_cells = dims[0] * dims[1] * dims[2];

        self.keys.resize(n, 0);
        let (origin, inv, dims_c) = (self.origin, self.inv_cell_size, self.dims);
        self.keys.par_iter_mut().zip(points.par_iter()).for_each(|(k, p)| {
            let c = coords(p, &origin, inv, &dims_c);
            *k = (c[0] + dims_c[0] * (c[1] + dims_c[1] * c[2])) as u32;
        });

        counting_sort(&self.keys, num_cells, &mut self.cell_start, &mut self.sorted);
    }

    /// Makes room for a lattice of `cells` cells without reallocating (the fluid grid takes
    /// the boundary grid's count, since a tank's fluid spreads within it: the step then
    /// allocates nothing as the fluid's bounding box grows).
    pub fn reserve_cells(&mut self, cells: usize) {
        let want = cells.saturating_add(1);
        if want > self.cell_start.capacity() {
            self.cell_start.reserve_exact(want - self.cell_start.len());
        }
    }

    /// The number of cells of the last build.
    pub fn cell_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// The point indices in cell order (ascending within a cell): a permutation of the points.
    #[inline]
    pub fn sorted(&self) -> &[u32] {
        &self.sorted
    }

    /// The linear cell key of each point (`x + nx (y + ny z)` of its clamped cell), the key
    /// [`sorted`](Self::sorted) is ordered by.
    #[inline]
    pub fn point_keys(&self) -> &[u32] {
        &self.keys
    }

    /// The integer cell coordinates of `p`, unclamped (may lie outside the grid).
    #[inline]
    pub fn raw_coords(&self, p: &Vec3) -> [i64; 3] {
        let q = (p - self.origin) * self.inv_cell_size;
        [q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64]
    }

    /// The grid's dimensions in cells.
    #[inline]
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The lower corner of cell (0, 0, 0) (m).
    #[inline]
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// The cell width (m).
    #[inline]
    pub fn cell_size(&self) -> Real {
        self.cell_size
    }

    /// The point indices in cell `cell` (ascending).
    #[inline]
    pub fn cell_points(&self, cell: usize) -> &[u32] {
        let a = self.cell_start[cell] as usize;
        let b = self.cell_start[cell + 1] as usize;
        &self.sorted[a..b]
    }

    /// Calls `f(j)` for every point in the 27 cells around raw coordinates `c` that exist,
    /// in a fixed order (z, y, x of the cells, then ascending index).
    #[inline]
    pub fn for_each_candidate(&self, c: [i64; 3], mut f: impl FnMut(u32)) {
        self.for_each_candidate_row(c, |row| row.iter().for_each(|&j| f(j)));
    }

    /// Calls `f` with the points of the 27 cells around raw coordinates `c`, one slice per
    /// row of up to three cells contiguous along x, in the order of
    /// [`UniformGrid::for_each_candidate`].
    #[inline]
    pub fn for_each_candidate_row(&self, c: [i64; 3], mut f: impl FnMut(&[u32])) {
        if self.sorted.is_empty() {
            return;
        }
        let range = |k: usize| {
            // Saturating: a point far outside the grid (raw coordinates near i64's limits)
            // has no candidates rather than an overflow.
            let lo = c[k].saturating_sub(1).max(0);
            let hi = c[k].saturating_add(1).min(self.dims[k] as i64 - 1);
            lo..=hi
        };
        for z in range(2) {
            for y in range(1) {
                let row = self.dims[0] * (y as usize + self.dims[1] * z as usize);
                let rx = range(0);
                if rx.is_empty() {
                    continue;
                }
                let a = self.cell_start[row + *rx.start() as usize] as usize;
                let b = self.cell_start[row + *rx.end() as usize + 1] as usize;
                // Cells along x are contiguous in `sorted`: one slice for the whole row.
                f(&self.sorted[a..b]);
            }
        }
    }
}

/// The cell width and the grid's dimensions for points spanning `extent`: the smallest integer
/// multiple `k min_cell` of the minimum width whose grid has at most `max_cells` cells (an
/// integer multiple, so that the 27-cell search stays exact and anchored lattices stay
/// aligned).
///
/// The cell count `prod_a (floor(e_a / (k c)) + 1)` does not grow with `k`, so `k` is found by
/// bisection between 1 and the closed-form bound `k_max = ceil(e_max / (c (M^(1/3) - 1))) + 1`,
/// at which every axis has at most `M^(1/3)` cells: at most about 64 evaluations, whatever the
/// extent (a particle far away, or a non-finite extent, costs no more than a compact scene).
/// A stable counting sort of the items `0..keys.len()` by their keys (each below `buckets`),
/// in compressed-row form: `order[start[b]..start[b + 1]]` are the items with key `b`, in
/// increasing order. `start` is cleared and filled (`buckets + 1` entries; its capacity grows
/// to twice what it needs when it grows, so that a slowly growing bucket count reallocates a
/// logarithmic number of times) and `order` resized to the item count; nothing else is
/// allocated. Used by the grid and by sph-turbulence's nearest-sample cells.
pub fn counting_sort(keys: &[u32], buckets: usize, start: &mut Vec<u32>, order: &mut Vec<u32>) {
    start.clear();
    if buckets + 1 > start.capacity() {
        start.reserve(2 * (buckets + 1));
    }
    start.resize(buckets + 1, 0);
    for &k in keys {
        start[k as usize + 1] += 1;
    }
    for b in 0..buckets {
        start[b + 1] += start[b];
    }
    order.resize(keys.len(), 0);
    // Scatter with `start[b]` as bucket b's cursor; afterwards `start[b]` holds the old
    // `start[b + 1]`, so one shift restores the starts.
    for (i, &k) in keys.iter().enumerate() {
        let slot = &mut start[k as usize];
        order[*slot as usize] = i as u32;
        *slot += 1;
    }
    for b in (1..=buckets).rev() {
        start[b] = start[b - 1];
    }
    start[0] = 0;
}

fn cell_size_for(extent: Vec3, min_cell: Real, max_cells: usize) -> (Real, [usize; 3]) {
    let dims_for = |cell: Real| {
        let d = |e: Real| ((e / cell).floor() as usize).saturating_add(1);
        [d(extent.x), d(extent.y), d(extent.z)]
    };
    let cells = |d: [usize; 3]| d[0].saturating_mul(d[1]).saturating_mul(d[2]);
    let at = |k: u64| {
        let cell = min_cell * k as Real;
        (cell, dims_for(cell))
    };
    let first = at(1);
    if cells(first.1) <= max_cells {
        return first;
    }
    let e_max = extent.x.max(extent.y).max(extent.z) as f64;
    let per_axis = (max_cells as f64).cbrt() - 1.0;
    let bound = (e_max / (min_cell as f64 * per_axis)).ceil() + 1.0;
    // `as u64` saturates (and maps NaN to 0), so the bisection below is bounded in any case.
    let mut hi = (bound as u64).max(2);
    if cells(at(hi).1) > max_cells {
        // Only rounding can get here; one cell per axis always fits.
        let cell = extent.x.max(extent.y).max(extent.z).max(min_cell);
        return (cell, dims_for(cell));
    }
    let mut lo = 1u64;
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if cells(at(mid).1) <= max_cells {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    at(hi)
}

#[inline]
fn coords(p: &Vec3, origin: &Vec3, inv: Real, dims: &[usize; 3]) -> [usize; 3] {
    let q = (p - origin) * inv;
    let c = |v: Real, d: usize| (v.max(0.0) as usize).min(d - 1);
    [c(q.x, dims[0]), c(q.y, dims[1]), c(q.z, dims[2])]
}

fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    if points.is_empty() {
        return (Vec3::zeros(), Vec3::zeros());
    }
    points
        .par_iter()
        .fold(
            || (Vec3::repeat(Real::MAX), Vec3::repeat(Real::MIN)),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        )
        .reduce(
            || (Vec3::repeat(Real::MAX), Vec3::repeat(Real::MIN)),
            |(a, b), (c, d)| (a.inf(&c), b.sup(&d)),
        )
}

/// The Morton (z-order) code of integer cell coordinates, 21 bits per axis.
#[inline]
pub fn morton_code(c: [i64; 3]) -> u64 {
    fn spread(v: u64) -> u64 {
        let mut x = v & 0x1f_ffff;
        x = (x | x << 32) & 0x1f_0000_0000_ffff;
        x = (x | x << 16) & 0x1f_0000_ff00_00ff;
        x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
        x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
        x = (x | x << 2) & 0x1249_2492_4924_9249;
        x
    }
    let u = |v: i64| v.max(0) as u64;
    spread(u(c[0])) | spread(u(c[1])) << 1 | spread(u(c[2])) << 2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_far_outside_the_grid_have_no_candidates_and_no_overflow() {
        let mut grid = UniformGrid::default();
        grid.build(&[Vec3::zeros(), Vec3::new(0.1, 0.1, 0.1)], 0.05);
        let far = grid.raw_coords(&Vec3::new(Real::NEG_INFINITY, 0.0, Real::MAX));
        let mut seen = 0;
        grid.for_each_candidate(far, |_| seen += 1);
        grid.for_each_candidate([i64::MIN, i64::MAX, 0], |_| seen += 1);
        assert_eq!(seen, 0);
        let mut near = 0;
        grid.for_each_candidate(grid.raw_coords(&Vec3::zeros()), |_| near += 1);
        assert!(near >= 1);
    }

    #[test]
    fn morton_interleaves_bits() {
        assert_eq!(morton_code([1, 0, 0]), 1);
        assert_eq!(morton_code([0, 1, 0]), 2);
        assert_eq!(morton_code([0, 0, 1]), 4);
        assert_eq!(morton_code([3, 3, 3]), 63);
    }

    /// The old sizing: grow the factor by one until the grid fits (the oracle).
    fn cell_size_by_counting(extent: Vec3, min_cell: Real, max_cells: usize) -> (Real, [usize; 3]) {
        let dims_for = |cell: Real| {
            let d = |e: Real| ((e / cell).floor() as usize).saturating_add(1);
            [d(extent.x), d(extent.y), d(extent.z)]
        };
        let mut factor = 1.0;
        let mut cell = min_cell;
        let mut dims = dims_for(cell);
        while dims[0] * dims[1] * dims[2] > max_cells {
            factor += 1.0;
            cell = min_cell * factor;
            dims = dims_for(cell);
        }
        (cell, dims)
    }

    #[test]
    fn cell_size_is_the_smallest_multiple_that_fits() {
        for (extent, c, m) in [
            (Vec3::new(4.0, 3.0, 1.5), 0.05, 1 << 20),
            (Vec3::new(4.0, 3.0, 1.5), 0.01, 1 << 20),
            (Vec3::new(40.0, 5.0, 1.0), 0.02, 1 << 20),
            (Vec3::new(100.0, 0.0, 0.0), 0.001, 1 << 20),
            (Vec3::new(7.3, 7.3, 7.3), 0.013, 3_000_000),
            (Vec3::new(0.0, 0.0, 0.0), 0.1, 1 << 20),
        ] {
            let (cell, dims) = cell_size_for(extent, c, m);
            assert_eq!((cell, dims), cell_size_by_counting(extent, c, m), "{extent:?} {c}");
            assert!(dims[0] * dims[1] * dims[2] <= m);
        }
    }

    #[test]
    fn a_point_far_away_or_at_infinity_sizes_the_grid_at_once() {
        // 1e9 m at h = 0.04 m: the old loop would have counted past 2^24 and never ended in f32.
        for far in [1.0e9 as Real, 3.0e38, Real::INFINITY] {
            let pts = [Vec3::zeros(), Vec3::new(0.01, 0.0, 0.0), Vec3::new(far, 0.0, 0.0)];
            let mut g = UniformGrid::default();
            g.build(&pts, 0.04);
            let d = g.dims();
            assert!(d[0] * d[1] * d[2] <= 1 << 20, "{far}: {d:?}");
            let total: usize = (0..d[0] * d[1] * d[2]).map(|c| g.cell_points(c).len()).sum();
            assert_eq!(total, pts.len());
        }
    }

    #[test]
    fn every_point_is_in_its_cell_once() {
        let pts: Vec<Vec3> = (0..1000)
            .map(|i| {
                let t = i as Real;
                Vec3::new((t * 0.37).sin(), (t * 0.11).cos(), (t * 0.07).sin() * 0.5)
            })
            .collect();
        let mut g = UniformGrid::default();
        g.build(&pts, 0.1);
        let mut seen = vec![0; pts.len()];
        let d = g.dims();
        for c in 0..d[0] * d[1] * d[2] {
            let pts_in = g.cell_points(c);
            assert!(pts_in.windows(2).all(|w| w[0] < w[1]));
            for &j in pts_in {
                seen[j as usize] += 1;
            }
        }
        assert!(seen.iter().all(|&s| s == 1));
    }
}
