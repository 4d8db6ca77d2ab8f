//! Deterministic parallel reductions: a chunking that depends only on `n` and a fixed
//! combination order, so that sums (energies, error averages) are bit-identical for any
//! thread count. Rayon's adaptive `reduce` would change float sums with the number of
//! threads. Partial sums live on the stack: the reductions allocate nothing.

use crate::real::Vec3;
use rayon::prelude::*;

/// The smallest chunk of a reduction.
pub const MIN_REDUCTION_CHUNK: usize = 2048;
/// The most chunks a reduction splits into (its partial sums live in a stack array).
pub const MAX_REDUCTION_CHUNKS: usize = 256;

#[inline]
fn chunking(n: usize) -> (usize, usize) {
    let chunk = MIN_REDUCTION_CHUNK.max(n.div_ceil(MAX_REDUCTION_CHUNKS));
    (chunk, n.div_ceil(chunk))
}

/// `sum_k term(indices[k], &gradients[k])` over one particle's pairs (its slices of a
/// [`crate::PairList`]'s `indices` and `gradients`) in four interleaved partial sums: pair `k`
/// goes to sum `k % 4`, the pairs after the last whole group of four to the first, and the
/// sums combine as `(s0 + s2) + (s1 + s3)`: a fixed order, so the same bits on every machine
/// and thread count. Four independent additions per step of the loop instead of one chain
/// hide the latency of the floating-point add, which otherwise bounds a solver's sweep over
/// the pairs; `zero` is the sum of no term.
#[inline(always)]
pub fn pair_sum<T, F>(indices: &[u32], gradients: &[Vec3], zero: T, mut term: F) -> T
where
    T: Copy + std::ops::Add<Output = T> + std::ops::AddAssign,
    F: FnMut(usize, &Vec3) -> T,
{
    let mut s = [zero; 4];
    let mut groups = indices.chunks_exact(4).zip(gradients.chunks_exact(4));
    for (j, g) in &mut groups {
        s[0] += term(j[0] as usize, &g[0]);
        s[1] += term(j[1] as usize, &g[1]);
        s[2] += term(j[2] as usize, &g[2]);
        s[3] += term(j[3] as usize, &g[3]);
    }
    let whole = indices.len().min(gradients.len()) / 4 * 4;
    for (&j, g) in indices[whole..].iter().zip(&gradients[whole..]) {
        s[0] += term(j as usize, g);
    }
    (s[0] + s[2]) + (s[1] + s[3])
}

/// `sum_{i < n} f(i)` in f64, deterministic for any thread count.
pub fn sum_f64<F>(n: usize, f: F) -> f64
where
    F: Fn(usize) -> f64 + Sync,
{
    let [s] = sum_many_f64::<1, _>(n, |i| [f(i)]);
    s
}

/// Several sums at once: `out[k] = sum_{i < n} f(i)[k]`, deterministic for any thread count.
pub fn sum_many_f64<const K: usize, F>(n: usize, f: F) -> [f64; K]
where
    F: Fn(usize) -> [f64; K] + Sync,
{
    let (chunk, chunks) = chunking(n);
    let mut partial = [[0.0f64; K]; MAX_REDUCTION_CHUNKS];
    partial[..chunks].par_iter_mut().enumerate().for_each(|(c, p)| {
        let lo = c * chunk;
        let hi = (lo + chunk).min(n);
        for i in lo..hi {
            let v = f(i);
            for k in 0..K {
                p[k] += v[k];
            }
        }
    });
    let mut out = [0.0f64; K];
    for p in &partial[..chunks] {
        for k in 0..K {
            out[k] += p[k];
        }
    }
    out
}

/// `max(0, max_{i < n} f(i))`; the maximum does not depend on the order, so any split is exact.
/// A NaN value makes the maximum NaN (`f64::max` alone would drop it, so that a diverging
/// state would read as a finite maximum).
pub fn max_f64<F>(n: usize, f: F) -> f64
where
    F: Fn(usize) -> f64 + Sync,
{
    (0..n).into_par_iter().map(&f).reduce(
        || 0.0,
        |a, b| if a.is_nan() || b.is_nan() { f64::NAN } else { a.max(b) },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_sum_is_the_sum_in_its_fixed_order() {
        let terms: Vec<f32> = (0..11).map(|k| 0.1 * k as f32 + 1e-3).collect();
        let indices: Vec<u32> = (0..11).collect();
        let gradients = [Vec3::zeros(); 11];
        for len in 0..terms.len() {
            let got = pair_sum(&indices[..len], &gradients[..len], 0.0f32, |j, _| terms[j]);
            let mut s = [0.0f32; 4];
            for k in 0..len {
                s[if k < len / 4 * 4 { k % 4 } else { 0 }] += terms[k];
            }
            assert_eq!(got, (s[0] + s[2]) + (s[1] + s[3]), "len {len}");
            let exact: f64 = terms[..len].iter().map(|&t| t as f64).sum();
            assert!((got as f64 - exact).abs() <= 1e-5 * exact.max(1.0));
        }
    }

    #[test]
    fn sums_are_identical_for_any_thread_count() {
        let f = |i: usize| ((i as f64) * 0.37).sin() * 1e-3 + 1.0 / (1.0 + i as f64);
        for n in [0, 1, 2047, 2049, 100_003, 1_000_001] {
            let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
            let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
            let a = one.install(|| sum_f64(n, f));
            let b = three.install(|| sum_f64(n, f));
            assert_eq!(a.to_bits(), b.to_bits(), "n = {n}");
            let c = one.install(|| sum_many_f64::<2, _>(n, |i| [f(i), 2.0 * f(i)]));
            let d = three.install(|| sum_many_f64::<2, _>(n, |i| [f(i), 2.0 * f(i)]));
            assert_eq!(c[1].to_bits(), d[1].to_bits());
            let exact: f64 = (0..n).map(f).sum();
            assert!((a - exact).abs() <= 1e-9 * exact.abs().max(1.0));
        }
    }

    #[test]
    fn max_is_the_maximum() {
        assert_eq!(max_f64(10, |i| (i as f64 - 3.0).abs()), 6.0);
        assert_eq!(max_f64(0, |_| 1.0), 0.0);
        assert!(max_f64(1000, |i| if i == 617 { f64::NAN } else { i as f64 }).is_nan());
    }
}
