//! The cubic spline kernel, Eq. (3) of Ye et al. (CGF 2024), in the normalisation of
//! Monaghan with `h` the **support radius** (h = 4r = 2d): `W = 0` for `|x| >= h`.

use crate::real::{PI, Real, Vec3};
use crate::simd::Avx2;

/// The cubic spline kernel of Eq. (3) and its gradient.
///
/// With `q = |x| / h` and `k = 8 / (pi h^3)`:
/// `W = k (6q^3 - 6q^2 + 1)` for `q <= 1/2`, `W = 2k (1 - q)^3` for `1/2 < q <= 1`, `0` beyond.
/// Its integral over space is 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubicSpline {
    support_radius_m: Real,
    inv_h: Real,
    k: Real,
    l: Real,
    w_zero: Real,
}

impl CubicSpline {
    /// A kernel with support radius `support_radius_m` (`h`, m). Positive by contract;
    /// callers validate user input before building a kernel.
    pub fn new(support_radius_m: Real) -> Self {
        let h = support_radius_m;
        let k = 8.0 / (PI * h * h * h);
        Self {
            support_radius_m: h,
            inv_h: 1.0 / h,
            k,
            l: 6.0 * k,
            w_zero: k,
        }
    }

    /// The kernel of a particle of radius `r`: support radius `h = 4 r`.
    pub fn for_particle_radius(particle_radius_m: Real) -> Self {
        Self::new(4.0 * particle_radius_m)
    }

    /// The support radius `h` (m).
    #[inline]
    pub fn support_radius(&self) -> Real {
        self.support_radius_m
    }

    /// `W(0)`, the self contribution.
    #[inline]
    pub fn w_zero(&self) -> Real {
        self.w_zero
    }

    /// `W(r)` for a distance `r >= 0` (m).
    #[inline]
    pub fn w_of_distance(&self, r: Real) -> Real {
        let q = r * self.inv_h;
        if q <= 0.5 {
            let q2 = q * q;
            self.k * (6.0 * q2 * q - 6.0 * q2 + 1.0)
        } else if q <= 1.0 {
            let a = 1.0 - q;
            2.0 * self.k * a * a * a
        } else {
            0.0
        }
    }

    /// `W(x)`.
    #[inline]
    pub fn w(&self, x: &Vec3) -> Real {
        self.w_of_distance(x.norm())
    }

    /// `dW/dr / r` at distance `r`: the gradient is this factor times `x`. Zero at and
    /// beyond `h` and for `r` below `1e-6 h` (where the direction is undefined).
    #[inline]
    pub fn grad_factor(&self, r: Real) -> Real {
        let q = r * self.inv_h;
        if !(1.0e-6..=1.0).contains(&q) {
            return 0.0;
        }
        let scale = self.l / (r * self.support_radius_m);
        if q <= 0.5 {
            scale * q * (3.0 * q - 2.0)
        } else {
            let a = 1.0 - q;
            -scale * a * a
        }
    }

    /// `grad W(x)` with respect to `x`; for `x = x_i - x_j` this is `grad_i W_ij`, which points
    /// from `i` toward `j`.
    #[inline]
    pub fn grad(&self, x: &Vec3) -> Vec3 {
        x * self.grad_factor(x.norm())
    }

    /// `W(x)` and `grad W(x)` together (one square root).
    #[inline]
    pub fn w_and_grad(&self, x: &Vec3) -> (Real, Vec3) {
        let r = x.norm();
        (self.w_of_distance(r), x * self.grad_factor(r))
    }
}

/// `if c { a } else { b }` written so that it compiles to a vector blend.
#[inline(always)]
fn select(c: bool, a: Real, b: Real) -> Real {
    if c { a } else { b }
}

/// The most displacements one call of [`CubicSpline::w_and_grad_block`] takes.
pub const KERNEL_BLOCK: usize = 64;

/// Displacements `x_i - x_j` of up to [`KERNEL_BLOCK`] pairs, as structure of arrays.
#[derive(Clone, Copy, Debug)]
pub struct DisplacementBlock {
    /// x components (m).
    pub x: [Real; KERNEL_BLOCK],
    /// y components (m).
    pub y: [Real; KERNEL_BLOCK],
    /// z components (m).
    pub z: [Real; KERNEL_BLOCK],
}

impl Default for DisplacementBlock {
    fn default() -> Self {
        Self {
            x: [0.0; KERNEL_BLOCK],
            y: [0.0; KERNEL_BLOCK],
            z: [0.0; KERNEL_BLOCK],
        }
    }
}

impl CubicSpline {
    /// `W` and `grad W` of the first `len` displacements of `block`, into `w[..len]` and
    /// `grad[..len]`: the same values, bit for bit, as [`CubicSpline::w_and_grad`] one pair at a
    /// time, but branch-free so that the loop runs in vector registers (AVX2 when the CPU has
    /// it: `avx2` from [`Avx2::detect`]).
    #[inline]
    pub fn w_and_grad_block(
        &self,
        block: &DisplacementBlock,
        len: usize,
        w: &mut [Real],
        grad: &mut [Vec3],
        avx2: Option<Avx2>,
    ) {
        let len = len.min(KERNEL_BLOCK);
        let mut factor = [0.0 as Real; KERNEL_BLOCK];
        #[cfg(all(target_arch = "x86_64", not(feature = "f64")))]
        if let Some(_proof) = avx2 {
            // SAFETY: an `Avx2` exists only when the CPU reports AVX2 (`Avx2::detect`).
            unsafe { self.block_avx2(block, len, &mut w[..len], &mut factor) };
        } else {
            self.block_body(block, len, &mut w[..len], &mut factor);
        }
        #[cfg(not(all(target_arch = "x86_64", not(feature = "f64"))))]
        {
            let _ = avx2;
            self.block_body(block, len, &mut w[..len], &mut factor);
        }
        for (t, g) in grad[..len].iter_mut().enumerate() {
            *g = Vec3::new(block.x[t] * factor[t], block.y[t] * factor[t], block.z[t] * factor[t]);
        }
    }

    /// [`CubicSpline::block_body`] compiled for AVX2.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(all(target_arch = "x86_64", not(feature = "f64")))]
    #[target_feature(enable = "avx2")]
    unsafe fn block_avx2(&self, block: &DisplacementBlock, len: usize, w: &mut [Real], factor: &mut [Real]) {
        self.block_body(block, len, w, factor);
    }

    /// The branch-free form of [`CubicSpline::w_of_distance`] and [`CubicSpline::grad_factor`],
    /// with the same operations in the same order.
    #[inline(always)]
    fn block_body(&self, block: &DisplacementBlock, len: usize, w: &mut [Real], factor: &mut [Real]) {
        let (k, l, h, inv_h) = (self.k, self.l, self.support_radius_m, self.inv_h);
        let xyz = block.x[..len].iter().zip(&block.y[..len]).zip(&block.z[..len]);
        for (((&x, &y), &z), (w, factor)) in xyz.zip(w.iter_mut().zip(factor.iter_mut())) {
            let r = (x * x + y * y + z * z).sqrt();
            let q = r * inv_h;
            let q2 = q * q;
            let a = 1.0 - q;
            let inner = k * (6.0 * q2 * q - 6.0 * q2 + 1.0);
            let outer = 2.0 * k * a * a * a;
            let scale = l / (r * h);
            let g_inner = scale * q * (3.0 * q - 2.0);
            let g_outer = -scale * a * a;
            // Selects, not branches: both pieces are computed, the masks pick one.
            let near = q <= 0.5;
            let within = q <= 1.0;
            let w_piece = select(near, inner, outer);
            *w = select(within, w_piece, 0.0);
            let g_piece = select(near, g_inner, g_outer);
            *factor = select(within & (q >= 1.0e-6), g_piece, 0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kernel() -> CubicSpline {
        CubicSpline::new(0.1)
    }

    #[test]
    fn integral_over_space_is_one() {
        // Radial quadrature: int 4 pi r^2 W(r) dr over [0, h] (composite Simpson, f64).
        let k = kernel();
        let h = k.support_radius() as f64;
        let n = 20_000;
        let dr = h / n as f64;
        let mut sum = 0.0f64;
        for i in 0..=n {
            let r = i as f64 * dr;
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            sum += w * 4.0 * std::f64::consts::PI * r * r * k.w_of_distance(r as Real) as f64;
        }
        let integral = sum * dr / 3.0;
        assert!((integral - 1.0).abs() < 1e-4, "integral {integral}");
    }

    #[test]
    fn integral_on_cartesian_lattice_is_one() {
        // A 3D midpoint sum, independent of the radial symmetry assumption.
        let k = kernel();
        let h = k.support_radius() as f64;
        let n = 120i32;
        let dx = 2.0 * h / n as f64;
        let mut sum = 0.0f64;
        for a in 0..n {
            for b in 0..n {
                for c in 0..n {
                    let p = |t: i32| -h + (t as f64 + 0.5) * dx;
                    let x = Vec3::new(p(a) as Real, p(b) as Real, p(c) as Real);
                    sum += k.w(&x) as f64;
                }
            }
        }
        let integral = sum * dx * dx * dx;
        assert!((integral - 1.0).abs() < 1e-3, "integral {integral}");
    }

    #[test]
    fn block_evaluation_equals_pairwise_evaluation_bit_for_bit() {
        let k = kernel();
        let h = k.support_radius();
        let mut block = DisplacementBlock::default();
        // Every branch: the origin, the inner and outer pieces, q = 1/2 and 1 exactly, beyond.
        let radii = [0.0, 1e-9, 0.1 * h, 0.5 * h, 0.5001 * h, 0.8 * h, h, 1.2 * h];
        let mut len = 0;
        for (a, &r) in radii.iter().enumerate() {
            for dir in [
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.36, -0.48, 0.8),
                Vec3::new(-0.6, 0.0, 0.8),
            ] {
                let x = dir * r * (1.0 + 1e-3 * a as Real);
                block.x[len] = x.x;
                block.y[len] = x.y;
                block.z[len] = x.z;
                len += 1;
            }
        }
        for avx2 in [None, Avx2::detect()] {
            let mut w = [0.0; KERNEL_BLOCK];
            let mut g = [Vec3::zeros(); KERNEL_BLOCK];
            k.w_and_grad_block(&block, len, &mut w, &mut g, avx2);
            for t in 0..len {
                let x = Vec3::new(block.x[t], block.y[t], block.z[t]);
                let (we, ge) = k.w_and_grad(&x);
                assert_eq!(w[t].to_bits(), we.to_bits(), "W at {x:?}");
                for c in 0..3 {
                    assert_eq!(g[t][c].to_bits(), ge[c].to_bits(), "grad W at {x:?}");
                }
            }
        }
    }

    #[test]
    fn vanishes_at_and_beyond_support() {
        let k = kernel();
        let h = k.support_radius();
        for r in [h, 1.0001 * h, 2.0 * h, 10.0 * h] {
            assert_eq!(k.w_of_distance(r), 0.0);
            assert_eq!(k.grad(&Vec3::new(r, 0.0, 0.0)), Vec3::zeros());
        }
        // Continuity at the support boundary.
        assert!(k.w_of_distance(0.999 * h) < 1e-6 * k.w_zero());
    }

    #[test]
    fn gradient_is_antisymmetric_and_points_inward() {
        let k = kernel();
        let x = Vec3::new(0.013, -0.021, 0.034);
        let g = k.grad(&x);
        let g_neg = k.grad(&-x);
        assert!((g + g_neg).norm() < 1e-6 * g.norm());
        // W decreases outward, so grad W(x_i - x_j) points from i toward j (along -x).
        assert!(g.dot(&x) < 0.0);
    }

    #[test]
    fn gradient_matches_finite_difference() {
        let k = CubicSpline::new(1.0);
        let eps: f64 = 1e-3;
        for &(x, y, z) in &[
            (0.1, 0.2, 0.05),
            (0.3, -0.1, 0.2),
            (0.5, 0.3, -0.2),
            (-0.6, 0.1, 0.1),
            (0.2, 0.2, 0.7),
        ] {
            let p = Vec3::new(x, y, z);
            let g = k.grad(&p);
            for axis in 0..3 {
                let mut a = p;
                let mut b = p;
                a[axis] += eps as Real;
                b[axis] -= eps as Real;
                let fd = (k.w(&a) as f64 - k.w(&b) as f64) / (2.0 * eps);
                let tol = 2e-3 * k.w_zero() as f64;
                assert!(
                    (fd - g[axis] as f64).abs() < tol,
                    "axis {axis} at {p:?}: fd {fd} vs {}",
                    g[axis]
                );
            }
        }
    }
}
