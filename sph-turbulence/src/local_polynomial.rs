//! A second-order local expansion as a plain quadratic polynomial per velocity component,
//! `u(d) = u0 + G d + (1/2) H[d, d]` about a centre `c` (`d = t - c`), which can be moved to
//! another centre exactly: the "local-to-local" translation of a fast multipole method
//! (Greengard and Rokhlin 1987, J. Comput. Phys. 73, 325; Dehnen 2014, Comput. Astrophys.
//! Cosmol. 1:1, section 2.2), which for a polynomial of degree two is re-expansion without
//! truncation:
//!
//! `u(delta + d') = [u0 + G delta + (1/2) H[delta, delta]] + [G + H[delta, .]] d' + (1/2) H[d', d']`.
//!
//! [`LocalExpansionSummation`](crate::LocalExpansionSummation) builds its expansions in the
//! form of its module documentation (`U + A x d - B d - (C d) x d - (1/2) |d|^2 W +
//! (1/2) E[d, d]`, 45 numbers), which is cheapest to accumulate vortex by vortex;
//! [`LocalPolynomial::from_coefficients`] rewrites one in this form (30 numbers), in which the
//! expansions of a cell and of the boxes inside it are shifted and added.

use sph_core::Real;

/// `u(d) = u0 + G d + (1/2) H[d, d]`: `g[i][j]` is `du_i / dd_j`, and `h[i][p]` the second
/// derivatives of `u_i` for the pairs `p` = `xx, yy, zz, xy, xz, yz` (velocities in the units
/// of the sum that produced them; without the `1 / 4 pi`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct LocalPolynomial {
    pub u0: [Real; 3],
    pub g: [[Real; 3]; 3],
    pub h: [[Real; 6]; 3],
}

/// The products `d_j d_k` of an offset for the pairs `xx, yy, zz, xy, xz, yz`, the mixed ones
/// doubled: a second-order form `(1/2) H[d, d]` with `H` as a pair list is
/// `(1/2) sum_p H_p pair_products(d)_p` (also the `E[d, d]` of the coefficient form).
#[inline(always)]
pub(crate) fn pair_products(d: [Real; 3]) -> [Real; 6] {
    [
        d[0] * d[0],
        d[1] * d[1],
        d[2] * d[2],
        2.0 * d[0] * d[1],
        2.0 * d[0] * d[2],
        2.0 * d[1] * d[2],
    ]
}

/// The index in a symmetric pair list `xx, yy, zz, xy, xz, yz` of the pair `(j, k)`.
const PAIR: [[usize; 3]; 3] = [[0, 3, 4], [3, 1, 5], [4, 5, 2]];

impl LocalPolynomial {
    /// The polynomial of the coefficients `k` of
    /// [`LocalExpansionSummation`](crate::LocalExpansionSummation) (`U, A, B, C, W, E`, the
    /// layout of its `far_coefficients`): `u0 = U`, `G = [A]x - B`, and `H` from
    /// `-(C d) x d - (1/2) |d|^2 W + (1/2) E[d, d]`.
    pub fn from_coefficients(k: &[Real; 45]) -> Self {
        let a = [k[3], k[4], k[5]];
        let b = |i: usize, j: usize| k[6 + 3 * i + j];
        let c = |i: usize, j: usize| k[15 + 3 * i + j];
        let w = [k[24], k[25], k[26]];
        let mut g = [[0.0; 3]; 3];
        for (i, row) in g.iter_mut().enumerate() {
            for (j, gij) in row.iter_mut().enumerate() {
                *gij = -b(i, j);
            }
        }
        // A x d = [A]x d.
        g[0][1] -= a[2];
        g[0][2] += a[1];
        g[1][0] += a[2];
        g[1][2] -= a[0];
        g[2][0] -= a[1];
        g[2][1] += a[0];
        let mut h = [[0.0; 6]; 3];
        for i in 0..3 {
            for p in 0..6 {
                h[i][p] = k[27 + 6 * i + p];
            }
            for p in 0..3 {
                h[i][p] -= w[i];
            }
        }
        // -(C d) x d, component by component (C_m the rows of C):
        // x: -(C_1 . d) z + (C_2 . d) y; y: -(C_2 . d) x + (C_0 . d) z; z: -(C_0 . d) y + (C_1 . d) x.
        // A term `alpha d_j^2` is `h_jj = 2 alpha`, a term `beta d_j d_k` (j != k) `h_jk = beta`.
        h[0][1] += 2.0 * c(2, 1);
        h[0][2] -= 2.0 * c(1, 2);
        h[0][3] += c(2, 0);
        h[0][4] -= c(1, 0);
        h[0][5] += c(2, 2) - c(1, 1);
        h[1][0] -= 2.0 * c(2, 0);
        h[1][2] += 2.0 * c(0, 2);
        h[1][3] -= c(2, 1);
        h[1][4] += c(0, 0) - c(2, 2);
        h[1][5] += c(0, 1);
        h[2][0] += 2.0 * c(1, 0);
        h[2][1] -= 2.0 * c(0, 1);
        h[2][3] += c(1, 1) - c(0, 0);
        h[2][4] += c(1, 2);
        h[2][5] -= c(0, 2);
        Self {
            u0: [k[0], k[1], k[2]],
            g,
            h,
        }
    }

    /// The value at the offset `d` from the centre.
    #[inline(always)]
    pub fn at(&self, d: [Real; 3]) -> [Real; 3] {
        let dd = pair_products(d);
        let mut u = [0.0; 3];
        for i in 0..3 {
            let h = &self.h[i];
            let quadratic = h[0] * dd[0] + h[1] * dd[1] + h[2] * dd[2] + h[3] * dd[3] + h[4] * dd[4] + h[5] * dd[5];
            let g = &self.g[i];
            u[i] = self.u0[i] + (g[0] * d[0] + g[1] * d[1] + g[2] * d[2]) + 0.5 * quadratic;
        }
        u
    }

    /// The same polynomial about the centre moved by `delta` (the new centre minus the old):
    /// exact, up to rounding.
    pub fn shifted(&self, delta: [Real; 3]) -> Self {
        let mut g = self.g;
        for (i, row) in g.iter_mut().enumerate() {
            for (j, gij) in row.iter_mut().enumerate() {
                *gij += (0..3).map(|k| self.h[i][PAIR[j][k]] * delta[k]).sum::<Real>();
            }
        }
        Self {
            u0: self.at(delta),
            g,
            h: self.h,
        }
    }

    /// Adds `other` (about the same centre).
    pub fn add(&mut self, other: &Self) {
        for i in 0..3 {
            self.u0[i] += other.u0[i];
            for j in 0..3 {
                self.g[i][j] += other.g[i][j];
            }
            for p in 0..6 {
                self.h[i][p] += other.h[i][p];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic sequence in `[-1, 1)`.
    fn sequence(seed: u64) -> impl FnMut() -> Real {
        let mut state = seed;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            ((state >> 40) as Real / (1u64 << 23) as Real) - 1.0
        }
    }

    /// The form of `LocalExpansionSummation` evaluated term by term, in f64.
    fn coefficient_form(k: &[Real; 45], d: [Real; 3]) -> [f64; 3] {
        let k: Vec<f64> = k.iter().map(|&v| v as f64).collect();
        let d = d.map(|v| v as f64);
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let cd = [0, 1, 2].map(|i| (0..3).map(|j| k[15 + 3 * i + j] * d[j]).sum::<f64>());
        let a_x_d = cross([k[3], k[4], k[5]], d);
        let cd_x_d = cross(cd, d);
        let norm2 = d.iter().map(|v| v * v).sum::<f64>();
        let pairs = [
            d[0] * d[0],
            d[1] * d[1],
            d[2] * d[2],
            d[0] * d[1],
            d[0] * d[2],
            d[1] * d[2],
        ];
        [0, 1, 2].map(|i| {
            let bd = (0..3).map(|j| k[6 + 3 * i + j] * d[j]).sum::<f64>();
            let e = &k[27 + 6 * i..33 + 6 * i];
            let edd = (0..3).map(|p| e[p] * pairs[p]).sum::<f64>() + 2.0 * (3..6).map(|p| e[p] * pairs[p]).sum::<f64>();
            k[i] + a_x_d[i] - bd - cd_x_d[i] - 0.5 * norm2 * k[24 + i] + 0.5 * edd
        })
    }

    /// Every one of the 45 coefficients lands in the right place: the polynomial agrees with
    /// the coefficient form at random offsets, for random coefficients.
    #[test]
    fn the_polynomial_equals_the_coefficient_form() {
        let mut next = sequence(0x9e37_79b9_7f4a_7c15);
        for _ in 0..50 {
            let k: [Real; 45] = std::array::from_fn(|_| next());
            let p = LocalPolynomial::from_coefficients(&k);
            for _ in 0..10 {
                let d = [next(), next(), next()];
                let want = coefficient_form(&k, d);
                let got = p.at(d);
                for i in 0..3 {
                    assert!((got[i] as f64 - want[i]).abs() < 2e-5, "{got:?} vs {want:?}");
                }
            }
        }
    }

    /// A shifted polynomial takes, about its new centre, the values the original takes about
    /// the old one, and shifting there and back returns the original.
    #[test]
    fn a_shift_moves_the_centre_exactly() {
        let mut next = sequence(0x2545_f491_4f6c_dd1d);
        for _ in 0..50 {
            let k: [Real; 45] = std::array::from_fn(|_| next());
            let p = LocalPolynomial::from_coefficients(&k);
            let delta = [next(), next(), next()].map(|v| 0.5 * v);
            let moved = p.shifted(delta);
            for _ in 0..10 {
                let d = [next(), next(), next()];
                let want = p.at([d[0] + delta[0], d[1] + delta[1], d[2] + delta[2]]);
                let got = moved.at(d);
                for i in 0..3 {
                    assert!((got[i] - want[i]).abs() < 2e-5, "{got:?} vs {want:?}");
                }
            }
            let back = moved.shifted(delta.map(|v| -v));
            for i in 0..3 {
                assert!((back.u0[i] - p.u0[i]).abs() < 2e-5);
                for j in 0..3 {
                    assert!((back.g[i][j] - p.g[i][j]).abs() < 2e-5);
                }
                assert_eq!(back.h[i], p.h[i]);
            }
        }
    }

    #[test]
    fn sums_add_term_by_term() {
        let mut next = sequence(7);
        let a = LocalPolynomial::from_coefficients(&std::array::from_fn(|_| next()));
        let b = LocalPolynomial::from_coefficients(&std::array::from_fn(|_| next()));
        let mut sum = a;
        sum.add(&b);
        let d = [0.3, -0.2, 0.7];
        let (ua, ub, us) = (a.at(d), b.at(d), sum.at(d));
        for i in 0..3 {
            assert!((us[i] - (ua[i] + ub[i])).abs() < 1e-5);
        }
    }
}
