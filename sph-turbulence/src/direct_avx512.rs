//! The AVX-512 build of the direct Biot-Savart sum ([`crate::biot_savart::DirectSummation`]):
//! 16 vortices per register, `r2^(-3/2)` from the reciprocal square root estimate
//! `vrsqrt14ps` refined by one Newton step, fused multiply-adds. f32 only.
//!
//! Per vortex and target: `d = t - x_k`, `r2 = |d|^2 + eps^2`,
//! `y = rsqrt14(r2) (3/2 - r2 rsqrt14(r2)^2 / 2)` (relative error about `3/2 e0^2` with the
//! estimate's `e0 < 2^-14`, below f32's rounding), `u += (s_k x d) y^3`, and zero where
//! `r2 = 0` (a vortex at the target with `eps = 0`), as the portable kernel's select.

use crate::biot_savart::VortexArrays;
use sph_core::Vec3;
use sph_core::real::PI;
use std::arch::x86_64::*;

/// The Biot-Savart velocity (with the `1 / 4 pi`) at each target of a chunk.
///
/// # Safety
/// The CPU must support AVX-512 F (and with it its fused multiply-adds).
#[target_feature(enable = "avx512f")]
pub(crate) unsafe fn sum_chunk(v: VortexArrays<'_>, targets: &[Vec3], out: &mut [Vec3], eps2: f32) {
    // With a core (`eps2 > 0`) every `r2` is positive and the zero-distance select is skipped.
    if eps2 > 0.0 {
        sum_chunk_with::<false>(v, targets, out, eps2);
    } else {
        sum_chunk_with::<true>(v, targets, out, eps2);
    }
}

/// [`sum_chunk`], with the select of `r2 = 0` if `SELECT_ZERO`.
#[inline]
#[target_feature(enable = "avx512f")]
fn sum_chunk_with<const SELECT_ZERO: bool>(v: VortexArrays<'_>, targets: &[Vec3], out: &mut [Vec3], eps2: f32) {
    // Every load below reads entries `< n` of slices at least `n` long.
    let n = [v.x.len(), v.y.len(), v.z.len(), v.sx.len(), v.sy.len(), v.sz.len()]
        .into_iter()
        .min()
        .unwrap_or(0);
    let full = n / 16 * 16;
    let rest = n - full;
    let rest_mask: __mmask16 = ((1u32 << rest) - 1) as __mmask16;
    let e2 = _mm512_set1_ps(eps2);
    for (o, t) in out.iter_mut().zip(targets) {
        let (tx, ty, tz) = (_mm512_set1_ps(t.x), _mm512_set1_ps(t.y), _mm512_set1_ps(t.z));
        let mut acc = [_mm512_setzero_ps(); 3];
        let mut k = 0;
        while k < full {
            // SAFETY: `k + 16 <= full <= n`, so the 16 entries from `k` are inside every slice.
            let block = unsafe { [v.x, v.y, v.z, v.sx, v.sy, v.sz].map(|a| _mm512_loadu_ps(a.as_ptr().add(k))) };
            add_block::<SELECT_ZERO>(block, tx, ty, tz, e2, &mut acc);
            k += 16;
        }
        if rest > 0 {
            // SAFETY: the mask enables the `rest` entries from `full`, all `< n`; masked-off
            // lanes are neither read nor faulted on, and read as zero (a zero strength).
            let block = unsafe {
                [v.x, v.y, v.z, v.sx, v.sy, v.sz].map(|a| _mm512_maskz_loadu_ps(rest_mask, a.as_ptr().add(full)))
            };
            add_block::<SELECT_ZERO>(block, tx, ty, tz, e2, &mut acc);
        }
        let s = 1.0 / (4.0 * PI);
        *o = Vec3::new(
            _mm512_reduce_add_ps(acc[0]) * s,
            _mm512_reduce_add_ps(acc[1]) * s,
            _mm512_reduce_add_ps(acc[2]) * s,
        );
    }
}

/// Adds 16 vortices' `(s_k x d) r2^(-3/2)` to the accumulators (`0` where `r2 = 0` if
/// `SELECT_ZERO`).
#[inline]
#[target_feature(enable = "avx512f")]
fn add_block<const SELECT_ZERO: bool>(
    [x, y, z, sx, sy, sz]: [__m512; 6],
    tx: __m512,
    ty: __m512,
    tz: __m512,
    e2: __m512,
    acc: &mut [__m512; 3],
) {
    let dx = _mm512_sub_ps(tx, x);
    let dy = _mm512_sub_ps(ty, y);
    let dz = _mm512_sub_ps(tz, z);
    let r2 = _mm512_fmadd_ps(dx, dx, _mm512_fmadd_ps(dy, dy, _mm512_fmadd_ps(dz, dz, e2)));
    let y0 = _mm512_rsqrt14_ps(r2);
    let half_r2_y0 = _mm512_mul_ps(_mm512_mul_ps(_mm512_set1_ps(0.5), r2), y0);
    let y1 = _mm512_mul_ps(y0, _mm512_fnmadd_ps(half_r2_y0, y0, _mm512_set1_ps(1.5)));
    let inv = _mm512_mul_ps(_mm512_mul_ps(y1, y1), y1);
    let inv = if SELECT_ZERO {
        let positive = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(r2, _mm512_setzero_ps());
        _mm512_maskz_mov_ps(positive, inv)
    } else {
        inv
    };
    let cx = _mm512_fmsub_ps(sy, dz, _mm512_mul_ps(sz, dy));
    let cy = _mm512_fmsub_ps(sz, dx, _mm512_mul_ps(sx, dz));
    let cz = _mm512_fmsub_ps(sx, dy, _mm512_mul_ps(sy, dx));
    acc[0] = _mm512_fmadd_ps(cx, inv, acc[0]);
    acc[1] = _mm512_fmadd_ps(cy, inv, acc[1]);
    acc[2] = _mm512_fmadd_ps(cz, inv, acc[2]);
}
