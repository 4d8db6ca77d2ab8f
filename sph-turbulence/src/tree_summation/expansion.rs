//! The regularised Biot-Savart kernel `K(r) = r / (|r|^2 + eps^2)^(3/2)` near and far: the
//! exact sum over a leaf's vortices, and the Cartesian Taylor expansion of a node's sum about
//! its centre `c` (Lindsay and Krasny 2001, J. Comput. Phys. 172, section 3).
//!
//! With `d = t - c`, `y_k = x_k - c`, `q = |d|^2 + eps^2` and
//! `K(d - y) = K(d) - J_K(d) y + (1/2) H_K(d)[y, y] - ...`, where
//!
//! - `J_K(d) = I / q^(3/2) - 3 d d^T / q^(5/2)` (the Jacobian),
//! - `H_K(d)[y, y] = -3 (2 y (d . y) + d |y|^2) / q^(5/2) + 15 d (d . y)^2 / q^(7/2)`,
//!
//! the node's `sum_k s_k x K(t - x_k)` is, in terms of its moments
//! `S = sum s_k` (monopole), `D = sum s_k y_k^T` (dipole, 3x3) and
//! `Q_mjl = sum (s_k)_m (y_k)_j (y_k)_l` (quadrupole, 3x6 by the symmetry in `j, l`):
//!
//! - monopole: `S x d / q^(3/2)`;
//! - dipole: `- sum s_k x (J_K y_k) = -a(D) / q^(3/2) + 3 (D d) x d / q^(5/2)`, where
//!   `a(D)_i = eps_ijk D_jk` is the axial vector of `D` (`sum s_k x y_k = a(D)`,
//!   `sum s_k (d . y_k) = D d`);
//! - quadrupole: `(1/2) sum s_k x H_K[y_k, y_k] = g1 a(M) + (g1 / 2) T x d + (g2 / 2) (M d) x d`,
//!   with `M_mn = sum_l Q_mnl d_l`, `T_m = sum_j Q_mjj`, `g1 = -3 / q^(5/2)`, `g2 = 15 / q^(7/2)`.
//!
//! Each is `O(1)` per node. Moments are accumulated in f64 and stored as [`Real`].

use crate::biot_savart::VortexArrays;
use sph_core::Real;

/// The moments of a node's vortices about its expansion centre.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Moments {
    /// `S = sum s_k` (m^3/s).
    pub s: [Real; 3],
    /// `D[i][j] = sum (s_k)_i (y_k)_j` (m^4/s).
    pub d: [[Real; 3]; 3],
    /// `Q[m][p]`, `p` the symmetric pair `xx, yy, zz, xy, xz, yz` (m^5/s).
    pub q: [[Real; 6]; 3],
}

impl Moments {
    /// The moments about `centre` of the vortices `positions[k]`, `strengths[k]`.
    pub fn about(centre: [f64; 3], points: impl Iterator<Item = ([Real; 3], [Real; 3])>) -> Self {
        let mut s = [0.0f64; 3];
        let mut d = [[0.0f64; 3]; 3];
        let mut q = [[0.0f64; 6]; 3];
        for (x, sk) in points {
            let y = [
                x[0] as f64 - centre[0],
                x[1] as f64 - centre[1],
                x[2] as f64 - centre[2],
            ];
            let pairs = [
                y[0] * y[0],
                y[1] * y[1],
                y[2] * y[2],
                y[0] * y[1],
                y[0] * y[2],
                y[1] * y[2],
            ];
            for m in 0..3 {
                let sm = sk[m] as f64;
                s[m] += sm;
                for j in 0..3 {
                    d[m][j] += sm * y[j];
                }
                for p in 0..6 {
                    q[m][p] += sm * pairs[p];
                }
            }
        }
        Self {
            s: s.map(|v| v as Real),
            d: d.map(|r| r.map(|v| v as Real)),
            q: q.map(|r| r.map(|v| v as Real)),
        }
    }
}

/// The number of targets evaluated together, one per lane (one traversal per group).
pub(crate) const GROUP: usize = 8;

/// One group of target points or of velocities, in lanes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Lanes {
    pub x: [Real; GROUP],
    pub y: [Real; GROUP],
    pub z: [Real; GROUP],
}

/// How the far field forms `a b + c`: rounded twice ([`Separate`], the portable and AVX2
/// builds, which give the same bits) or once ([`Fused`], only instantiated in a build compiled
/// with fused multiply-adds, where `mul_add` is one instruction; elsewhere it would call the C
/// library's software `fma`).
pub(crate) trait MulAdd {
    /// `a b + c`.
    fn mul_add(a: Real, b: Real, c: Real) -> Real;
}

/// `a b + c` as a product and a sum.
pub(crate) struct Separate;

impl MulAdd for Separate {
    #[inline(always)]
    fn mul_add(a: Real, b: Real, c: Real) -> Real {
        a * b + c
    }
}

/// `a b + c` with one rounding.
pub(crate) struct Fused;

impl MulAdd for Fused {
    #[inline(always)]
    fn mul_add(a: Real, b: Real, c: Real) -> Real {
        a.mul_add(b, c)
    }
}

/// Adds the expansion of a node's `sum_k s_k x K(t - x_k)` (without the `1 / 4 pi`) about
/// `centre`, to the dipole term or to the quadrupole term if `QUADRUPOLE`, at each target
/// lane of `t` to `u` (the equations of the module; lanes in parallel, straight-line vector
/// arithmetic, its products and sums formed as `F` says).
#[inline(always)]
pub(crate) fn far_field_group<const QUADRUPOLE: bool, F: MulAdd>(
    m: &Moments,
    centre: [Real; 3],
    t: &Lanes,
    eps2: Real,
    u: &mut Lanes,
) {
    let fma = F::mul_add;
    let [s0, s1, s2] = m.s;
    let d = &m.d;
    // a(D), the axial vector of the dipole tensor: sum s_k x y_k.
    let (a0, a1, a2) = (d[1][2] - d[2][1], d[2][0] - d[0][2], d[0][1] - d[1][0]);
    let q = &m.q;
    // T_m = sum_j Q_mjj = sum (s_k)_m |y_k|^2.
    let (t0, t1, t2) = (
        q[0][0] + q[0][1] + q[0][2],
        q[1][0] + q[1][1] + q[1][2],
        q[2][0] + q[2][1] + q[2][2],
    );
    // `a x + b y + c z`.
    let dot = |a: Real, b: Real, c: Real, x: Real, y: Real, z: Real| fma(a, x, fma(b, y, c * z));
    for l in 0..GROUP {
        let x = t.x[l] - centre[0];
        let y = t.y[l] - centre[1];
        let z = t.z[l] - centre[2];
        let inv_q = 1.0 / fma(x, x, fma(y, y, fma(z, z, eps2)));
        let f3 = inv_q * inv_q.sqrt();
        let f5 = f3 * inv_q;
        // D d = sum s_k (d . y_k).
        let dd0 = dot(d[0][0], d[0][1], d[0][2], x, y, z);
        let dd1 = dot(d[1][0], d[1][1], d[1][2], x, y, z);
        let dd2 = dot(d[2][0], d[2][1], d[2][2], x, y, z);
        // u = w x d + r: the monopole and the dipole.
        let f5_3 = 3.0 * f5;
        let mut w0 = fma(s0, f3, f5_3 * dd0);
        let mut w1 = fma(s1, f3, f5_3 * dd1);
        let mut w2 = fma(s2, f3, f5_3 * dd2);
        let mut r0 = -f3 * a0;
        let mut r1 = -f3 * a1;
        let mut r2 = -f3 * a2;
        if QUADRUPOLE {
            let g1 = -3.0 * f5;
            let g2 = 15.0 * f5 * inv_q;
            // M_mn = sum_l Q_mnl d_l.
            let m00 = dot(q[0][0], q[0][3], q[0][4], x, y, z);
            let m01 = dot(q[0][3], q[0][1], q[0][5], x, y, z);
            let m02 = dot(q[0][4], q[0][5], q[0][2], x, y, z);
            let m10 = dot(q[1][0], q[1][3], q[1][4], x, y, z);
            let m11 = dot(q[1][3], q[1][1], q[1][5], x, y, z);
            let m12 = dot(q[1][4], q[1][5], q[1][2], x, y, z);
            let m20 = dot(q[2][0], q[2][3], q[2][4], x, y, z);
            let m21 = dot(q[2][3], q[2][1], q[2][5], x, y, z);
            let m22 = dot(q[2][4], q[2][5], q[2][2], x, y, z);
            w0 += 0.5 * fma(g1, t0, g2 * dot(m00, m01, m02, x, y, z));
            w1 += 0.5 * fma(g1, t1, g2 * dot(m10, m11, m12, x, y, z));
            w2 += 0.5 * fma(g1, t2, g2 * dot(m20, m21, m22, x, y, z));
            r0 = fma(g1, m12 - m21, r0);
            r1 = fma(g1, m20 - m02, r1);
            r2 = fma(g1, m01 - m10, r2);
        }
        u.x[l] += fma(w1, z, fma(-w2, y, r0));
        u.y[l] += fma(w2, x, fma(-w0, z, r1));
        u.z[l] += fma(w0, y, fma(-w1, x, r2));
    }
}

/// Adds the exact `sum_k s_k x (t - x_k) / (|t - x_k|^2 + eps^2)^(3/2)` (without the
/// `1 / 4 pi`) over `v` at each target lane of `t` to `u`: the kernel of `DirectSummation`,
/// a vortex at exactly the target contributing nothing. Vortices in order, lanes in
/// parallel (straight-line vector arithmetic, no branch).
#[inline(always)]
pub(crate) fn near_field_group(v: VortexArrays<'_>, t: &Lanes, eps2: Real, u: &mut Lanes) {
    let vortices = v.x.iter().zip(v.y).zip(v.z).zip(v.sx).zip(v.sy).zip(v.sz);
    for (((((&x, &y), &z), &sx), &sy), &sz) in vortices {
        for l in 0..GROUP {
            let dx = t.x[l] - x;
            let dy = t.y[l] - y;
            let dz = t.z[l] - z;
            let r2 = dx * dx + dy * dy + dz * dz + eps2;
            let inv = 1.0 / (r2 * r2.sqrt());
            let inv = if r2 > 0.0 { inv } else { 0.0 };
            u.x[l] += (sy * dz - sz * dy) * inv;
            u.y[l] += (sz * dx - sx * dz) * inv;
            u.z[l] += (sx * dy - sy * dx) * inv;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sum_k s_k x K(t - x_k)` in f64.
    fn exact(points: &[([Real; 3], [Real; 3])], t: [f64; 3], eps: f64) -> [f64; 3] {
        let mut u = [0.0; 3];
        for (x, s) in points {
            let r = [t[0] - x[0] as f64, t[1] - x[1] as f64, t[2] - x[2] as f64];
            let q = r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + eps * eps;
            let f = q.powf(-1.5);
            let s = s.map(|c| c as f64);
            u[0] += (s[1] * r[2] - s[2] * r[1]) * f;
            u[1] += (s[2] * r[0] - s[0] * r[2]) * f;
            u[2] += (s[0] * r[1] - s[1] * r[0]) * f;
        }
        u
    }

    /// The expansion at one target `c + d` (in every lane).
    fn far_field(m: &Moments, d: [Real; 3], eps2: Real, quadrupole: bool) -> [Real; 3] {
        let t = Lanes {
            x: [d[0]; GROUP],
            y: [d[1]; GROUP],
            z: [d[2]; GROUP],
        };
        let mut u = Lanes::default();
        if quadrupole {
            far_field_group::<true, Separate>(m, [0.0; 3], &t, eps2, &mut u);
        } else {
            far_field_group::<false, Separate>(m, [0.0; 3], &t, eps2, &mut u);
        }
        assert!((1..GROUP).all(|l| (u.x[l], u.y[l], u.z[l]) == (u.x[0], u.y[0], u.z[0])));
        [u.x[0], u.y[0], u.z[0]]
    }

    fn error(a: [Real; 3], b: [f64; 3]) -> f64 {
        let e: f64 = (0..3).map(|i| (a[i] as f64 - b[i]).powi(2)).sum();
        let n: f64 = b.iter().map(|c| c * c).sum();
        (e / n).sqrt()
    }

    /// A pair of opposite vortices (zero net strength, so the monopole is zero and everything
    /// is in the dipole and beyond) of separation `h` at distance `R`: relative to the field
    /// (the dipole's, `~ h / R^3`), the dipole expansion's error (its first neglected term,
    /// `~ h^2 / R^4`) falls as `h / R`, the quadrupole's as `(h / R)^2`; a wrong sign of the
    /// dipole term would give an error of 200 %.
    #[test]
    fn the_expansion_matches_a_far_two_vortex_cluster() {
        let c = [0.1f64, -0.2, 0.3];
        let points: Vec<([Real; 3], [Real; 3])> = vec![
            ([0.1 + 0.01, -0.2 + 0.004, 0.3 - 0.006], [0.3, -0.5, 0.8]),
            ([0.1 - 0.008, -0.2 - 0.005, 0.3 + 0.007], [-0.3, 0.5, -0.8]),
        ];
        let m = Moments::about(c, points.iter().copied());
        assert!(m.s.iter().all(|&s| s.abs() < 1e-7));
        let dir = [0.48f64, 0.6, 0.64];
        let mut previous = None;
        for distance in [0.2f64, 0.4, 0.8] {
            let t = [0, 1, 2].map(|a| c[a] + dir[a] * distance);
            let d = [(t[0] - c[0]) as Real, (t[1] - c[1]) as Real, (t[2] - c[2]) as Real];
            let reference = exact(
                &points,
                [d[0] as f64 + c[0], d[1] as f64 + c[1], d[2] as f64 + c[2]],
                0.01,
            );
            let e2 = error(far_field(&m, d, 1e-4, false), reference);
            let e3 = error(far_field(&m, d, 1e-4, true), reference);
            println!("distance {distance}: dipole {e2:.3e}, quadrupole {e3:.3e}");
            assert!(e2 < 0.1, "dipole at distance {distance}: {e2}");
            assert!(e3 < e2, "quadrupole {e3} vs dipole {e2}");
            if let Some((p2, p3)) = previous {
                // Doubling the distance: (1/2)^1 for the dipole (relative error ~ h / R), (1/2)^2 for the quadrupole.
                let (r2, r3): (f64, f64) = (e2 / p2, e3 / p3);
                assert!(r2 < 0.6, "dipole error ratio {r2}");
                assert!(r3 < 0.3, "quadrupole error ratio {r3}");
            }
            previous = Some((e2, e3));
        }
    }

    /// A single vortex off the centre: monopole plus dipole reproduce the shift to first order.
    #[test]
    fn a_shifted_single_vortex_needs_the_dipole() {
        let c = [0.0f64; 3];
        let points: Vec<([Real; 3], [Real; 3])> = vec![([0.01, 0.0, 0.0], [0.0, 0.0, 1.0])];
        let m = Moments::about(c, points.iter().copied());
        let d: [Real; 3] = [0.0, 0.5, 0.0];
        let reference = exact(&points, [0.0, 0.5, 0.0], 0.0);
        let monopole_only = Moments {
            d: [[0.0; 3]; 3],
            q: [[0.0; 6]; 3],
            ..m
        };
        let e1 = error(far_field(&monopole_only, d, 0.0, false), reference);
        let e2 = error(far_field(&m, d, 0.0, false), reference);
        assert!(e2 < e1 / 10.0, "dipole {e2} vs monopole {e1}");
    }

    #[test]
    fn the_near_field_skips_a_vortex_at_the_target() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
        let zeros = [0.0; 10];
        let ones = [1.0; 10];
        let v = VortexArrays {
            x: &x,
            y: &zeros,
            z: &zeros,
            sx: &zeros,
            sy: &zeros,
            sz: &ones,
        };
        let t = Lanes {
            x: [9.0; GROUP],
            ..Default::default()
        };
        let mut u = Lanes::default();
        near_field_group(v, &t, 0.0, &mut u);
        // s x (t - x_k) = z x (9 - k) x: along +y, 1 / (9 - k)^2 each.
        let expected: f64 = (1..10).map(|k| 1.0 / (k as f64 * k as f64)).sum();
        for l in 0..GROUP {
            assert!(u.x[l] == 0.0 && u.z[l] == 0.0 && u.y[l].is_finite());
            assert!((u.y[l] as f64 - expected).abs() < 1e-5, "{u:?}");
        }
    }
}
