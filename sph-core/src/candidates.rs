//! The inner loop of the neighbour search: from the candidates gathered for one grid cell,
//! select those closer than the support radius to one query point.
//!
//! The candidates are kept as structure-of-arrays padded to a multiple of [`LANES`] with
//! sentinels at infinity, so that the selection runs in whole 8-lane blocks. On x86-64 CPUs
//! with AVX2 the block is tested and left-packed in registers (compare, movemask, a
//! permutation looked up by the mask, one unaligned store, advance by the mask's popcount);
//! elsewhere a branch-free scalar loop does the same. Both compute the squared distance with
//! the same operations in the same order (no fused multiply-add), so they select exactly the
//! same neighbours in the same order on every machine.

use crate::real::{Real, Vec3};
use crate::simd::Avx2;

/// The block width of the selection (eight f32 lanes of an AVX2 register).
pub const LANES: usize = 8;

/// The index of a padding sentinel; it is never selected (its position is at infinity).
const SENTINEL: u32 = u32::MAX;

/// The candidates of one cell: indices and coordinates, padded to a multiple of [`LANES`].
#[derive(Clone, Debug, Default)]
pub struct CandidateBlock {
    index: Vec<u32>,
    x: Vec<Real>,
    y: Vec<Real>,
    z: Vec<Real>,
}

impl CandidateBlock {
    /// Room for `n` candidates without reallocating.
    pub fn reserve(&mut self, n: usize) {
        let n = n.next_multiple_of(LANES);
        for v in [&mut self.x, &mut self.y, &mut self.z] {
            v.reserve(n.saturating_sub(v.len()));
        }
        self.index.reserve(n.saturating_sub(self.index.len()));
    }

    /// Forgets every candidate (keeps the capacity).
    pub fn clear(&mut self) {
        self.index.clear();
        self.x.clear();
        self.y.clear();
        self.z.clear();
    }

    /// Appends the candidates `row`, at their positions in `points`.
    #[inline]
    pub fn extend_from_row(&mut self, row: &[u32], points: &[Vec3]) {
        self.index.extend_from_slice(row);
        self.x.extend(row.iter().map(|&j| points[j as usize].x));
        self.y.extend(row.iter().map(|&j| points[j as usize].y));
        self.z.extend(row.iter().map(|&j| points[j as usize].z));
    }

    /// Pads with sentinels to a whole number of blocks; call once after the last `push`.
    pub fn seal(&mut self) {
        while !self.index.len().is_multiple_of(LANES) {
            self.index.push(SENTINEL);
            self.x.push(Real::INFINITY);
            self.y.push(Real::INFINITY);
            self.z.push(Real::INFINITY);
        }
    }

    /// The padded length: the size `out` of [`select_within`] must have at least.
    #[inline]
    pub fn padded_len(&self) -> usize {
        self.index.len()
    }
}

/// Writes to the front of `out`, in candidate order, the indices of the candidates whose
/// squared distance to `xi` is below `h2`, leaving out `self_index` (pass [`u32::MAX`] to keep
/// all), and returns how many there are. `out.len()` must be at least
/// [`CandidateBlock::padded_len`]; entries past the returned count are scratch. With `avx2`
/// the AVX2 build runs (same result, same order).
#[inline]
pub fn select_within(
    xi: &Vec3,
    c: &CandidateBlock,
    h2: Real,
    self_index: u32,
    out: &mut [u32],
    avx2: Option<Avx2>,
) -> usize {
    assert!(
        out.len() >= c.padded_len(),
        "selection buffer shorter than the candidates"
    );
    debug_assert_eq!(c.padded_len() % LANES, 0);
    #[cfg(all(target_arch = "x86_64", not(feature = "f64")))]
    if let Some(_proof) = avx2 {
        // SAFETY: an `Avx2` exists only when the CPU reports AVX2 (`Avx2::detect`), and
        // `out` is at least as long as the padded candidate arrays (asserted above).
        return unsafe { select_avx2(xi, c, h2, self_index, out) };
    }
    let _ = avx2;
    select_scalar(xi, c, h2, self_index, out)
}

/// The portable selection: every candidate is written, the count advances only for accepted
/// ones (about one candidate in seven is a neighbour, so a branch would mispredict often).
fn select_scalar(xi: &Vec3, c: &CandidateBlock, h2: Real, self_index: u32, out: &mut [u32]) -> usize {
    let mut count = 0usize;
    for (((&j, &x), &y), &z) in c.index.iter().zip(&c.x).zip(&c.y).zip(&c.z) {
        let dx = xi.x - x;
        let dy = xi.y - y;
        let dz = xi.z - z;
        let d2 = dx * dx + dy * dy + dz * dz;
        out[count] = j;
        count += (d2 < h2 && j != self_index) as usize;
    }
    count
}

/// For each 8-bit mask, the lanes of its set bits in ascending order (the rest zero): the
/// permutation that packs the accepted lanes of a block to its front.
#[cfg(all(target_arch = "x86_64", not(feature = "f64")))]
static PACK: [[u32; LANES]; 256] = {
    let mut table = [[0u32; LANES]; 256];
    let mut mask = 0;
    while mask < 256 {
        let mut lane = 0;
        let mut next = 0;
        while lane < LANES {
            if mask & (1 << lane) != 0 {
                table[mask][next] = lane as u32;
                next += 1;
            }
            lane += 1;
        }
        mask += 1;
    }
    table
};

/// [`select_scalar`] in AVX2 registers, eight candidates at a time.
///
/// # Safety
/// The CPU must support AVX2, and `out.len() >= c.padded_len()`.
#[cfg(all(target_arch = "x86_64", not(feature = "f64")))]
#[target_feature(enable = "avx2")]
unsafe fn select_avx2(xi: &Vec3, c: &CandidateBlock, h2: f32, self_index: u32, out: &mut [u32]) -> usize {
    use std::arch::x86_64::*;
    let n = c.padded_len();
    let (px, py, pz) = (_mm256_set1_ps(xi.x), _mm256_set1_ps(xi.y), _mm256_set1_ps(xi.z));
    let limit = _mm256_set1_ps(h2);
    let own = _mm256_set1_epi32(self_index as i32);
    let mut count = 0usize;
    let mut k = 0;
    while k < n {
        // SAFETY: k + LANES <= n, the common padded length of the four candidate arrays, and
        // the store writes out[count..count + LANES] with count <= k, so within out (len >= n).
        unsafe {
            let dx = _mm256_sub_ps(px, _mm256_loadu_ps(c.x.as_ptr().add(k)));
            let dy = _mm256_sub_ps(py, _mm256_loadu_ps(c.y.as_ptr().add(k)));
            let dz = _mm256_sub_ps(pz, _mm256_loadu_ps(c.z.as_ptr().add(k)));
            let d2 = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                _mm256_mul_ps(dz, dz),
            );
            let idx = _mm256_loadu_si256(c.index.as_ptr().add(k) as *const __m256i);
            let inside = _mm256_cmp_ps::<_CMP_LT_OQ>(d2, limit);
            let is_own = _mm256_castsi256_ps(_mm256_cmpeq_epi32(idx, own));
            let mask = _mm256_movemask_ps(_mm256_andnot_ps(is_own, inside)) as usize;
            let perm = _mm256_loadu_si256(PACK[mask].as_ptr() as *const __m256i);
            _mm256_storeu_si256(
                out.as_mut_ptr().add(count) as *mut __m256i,
                _mm256_permutevar8x32_epi32(idx, perm),
            );
            count += mask.count_ones() as usize;
        }
        k += LANES;
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn simd_and_scalar_select_the_same_in_the_same_order() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let mut block = CandidateBlock::default();
        for n in [0usize, 1, 7, 8, 9, 63, 270] {
            block.clear();
            let points: Vec<Vec3> = (0..3 * n)
                .map(|_| Vec3::new(rng.random::<Real>(), rng.random::<Real>(), rng.random::<Real>()))
                .collect();
            let row: Vec<u32> = (0..n as u32).map(|j| 3 * j).collect();
            block.extend_from_row(&row, &points);
            block.seal();
            let xi = Vec3::new(0.5, 0.5, 0.5);
            let own = if n > 2 { 6 } else { u32::MAX };
            let mut a = vec![0u32; block.padded_len()];
            let mut b = vec![0u32; block.padded_len()];
            let na = select_scalar(&xi, &block, 0.16, own, &mut a);
            let nb = select_within(&xi, &block, 0.16, own, &mut b, Avx2::detect());
            assert_eq!(a[..na], b[..nb], "n = {n}");
            // The oracle: a plain filter.
            let expect: Vec<u32> = (0..n)
                .filter(|&j| {
                    let d = xi - Vec3::new(block.x[j], block.y[j], block.z[j]);
                    d.x * d.x + d.y * d.y + d.z * d.z < 0.16 && block.index[j] != own
                })
                .map(|j| block.index[j])
                .collect();
            assert_eq!(a[..na], expect[..], "n = {n}");
        }
    }
}
