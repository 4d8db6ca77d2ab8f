//! The DFSPH factor (Bender and Koschier 2017, Eq. 11; `docs/methods.md` section 6).

use rayon::prelude::*;
use sph_core::{PairSums, Real, Vec3};

/// A denominator at or below this (1/m^2) gives a zero factor: the particle has (nearly) no
/// neighbours and takes no pressure (`docs/methods.md` section 6).
pub(crate) const MIN_FACTOR_DENOMINATOR: Real = 1.0e-5;

/// `f_i = 1 / (|sum_j V0 ∇W_ij + sum_b V_b ∇W_ib|^2 + sum_j |V0 ∇W_ij|^2)` (m^2), or 0 when
/// the denominator is at most [`MIN_FACTOR_DENOMINATOR`]. Boundaries enter only the first
/// sum: they do not move, so they contribute no second-order term. `-1 / f_i` is the diagonal
/// of the operator `A` of [`super::jacobi`]; it depends only on the positions.
///
/// Also the particle's own gradient sum `S_i = sum_j V0 ∇W_ij + sum_b V_b ∇W_ib` (1/m) into
/// `gradient_sums` (the solves' sweeps take the particle's own terms from it,
/// [`super::jacobi::KappaOperator`]) and the density rate
/// `D_i = sum_j V0 (v_i - v_j) . ∇W_ij + sum_b V_b (v_i - v_b) . ∇W_ib` (1/s) into `rates`:
/// the divergence solve's source. All come per particle from the [`PairSums`] of the lists and
/// velocities (measured by the simulation with the vorticity at the end of the last step, one
/// pass over the pairs for both), with `V0 = rest_volume`: `S_i` is
/// [`PairSums::volume_gradient`], `D_i` [`PairSums::density_rate`] and
/// `sum_j |V0 ∇W_ij|^2 = V0^2 Q_i` with `Q_i` [`PairSums::gradient_squared`].
pub(crate) fn factors_and_rates_from_sums(
    sums: &PairSums,
    rest_volume: Real,
    out: &mut [Real],
    gradient_sums: &mut [Vec3],
    rates: &mut [Real],
) {
    let v0 = rest_volume;
    out.par_iter_mut()
        .zip(gradient_sums.par_iter_mut())
        .zip(rates.par_iter_mut())
        .enumerate()
        .for_each(|(i, ((f, gsum), rate_i))| {
            *rate_i = sums.density_rate[i];
            let sum = sums.volume_gradient[i];
            *gsum = sum;
            let denominator = sum.norm_squared() + v0 * v0 * sums.gradient_squared[i];
            *f = if denominator > MIN_FACTOR_DENOMINATOR {
                1.0 / denominator
            } else {
                0.0
            };
        });
}
