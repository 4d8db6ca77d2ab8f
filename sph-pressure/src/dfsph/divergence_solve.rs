//! The DFSPH divergence-free solve (Bender and Koschier 2017, Algorithm 2; `docs/methods.md`
//! section 6), run in `correct_divergence` on `u(n)` at the start of the step.

use super::kappa_solve::{KappaStage, StageSource, solve_kappa};
use super::{DfsphFields, DfsphParams, DfsphScratch};
use crate::iteration::StopRule;
use rayon::prelude::*;
use sph_core::{Real, SolveReport, StepContext};

/// Removes the compressive part of the velocity divergence and applies the pressure
/// acceleration (the shared solve, [`solve_kappa`]):
///
/// - Source: `s_i = -max(D_i, 0)` with the density rate
///   `D_i = sum_j V0 (v_i - v_j) . ∇W_ij + sum_b V_b (v_i - v_b) . ∇W_ib` (1/s): only
///   compression counts, and particles with fewer than `divergence_min_neighbors` neighbours
///   (fluid and boundary; default 20, for 3D) get no source, because their rate is dominated by
///   the particle deficiency at the free surface. `D_i` comes from `prepare`
///   (`factors_and_rates_from_sums`), measured on the same `u(n)` in the pass of the factors
///   (`correct_divergence` reruns `prepare` when it was not).
/// - Warm start `kappa_v = warm_start_fraction * kappa_v(previous step) * dt_prev / dt`: the
///   velocity change `dt a(kappa_v)` is what carries over, so the unknown is rescaled to this
///   `dt` (`previous_dt_s`, 0 before the first solve, which starts from zero anyway).
/// - Relaxed Jacobi on `dt (A kappa_v) = s` (see [`super::jacobi`]) until the mean remaining
///   compression rate is at most `max_divergence_error_percent` % of rho0 per `dt`, after at
///   least `min_divergence_iterations` and at most `max_divergence_iterations` sweeps.
/// - Then `v_i += dt a_i(kappa_v)` and `kappa_v` is stored.
///
/// The reported error is the remaining mean compression rate times `dt`, in percent of rho0.
pub(crate) fn divergence_solve(
    ctx: &mut StepContext<'_>,
    params: &DfsphParams,
    fields: DfsphFields,
    scratch: &mut DfsphScratch,
    previous_dt_s: Real,
) -> SolveReport {
    let dt = ctx.dt;
    let tolerance_percent = params.max_divergence_error_percent;
    let nb = ctx.neighbors;
    let min_neighbors = params.divergence_min_neighbors as usize;
    let compression_rate = |rates: &[Real], source: &mut [Real]| {
        source.par_iter_mut().enumerate().for_each(|(i, s)| {
            *s = if nb.fluid.count(i) + nb.boundary.count(i) < min_neighbors {
                0.0
            } else {
                -rates[i].max(0.0)
            };
        });
    };
    let stage = KappaStage {
        tau: dt,
        source: StageSource::FromRates(&compression_rate),
        field: fields.kappa_v,
        warm_start_factor: params.warm_start_fraction * if previous_dt_s > 0.0 { previous_dt_s / dt } else { 1.0 },
        rule: StopRule {
            min_iterations: params.min_divergence_iterations,
            max_iterations: params.max_divergence_iterations,
            tolerance: tolerance_percent as f64 * 0.01 / dt as f64,
        },
        tolerance_percent,
        error_scale: dt as f64,
    };
    solve_kappa(ctx, params, scratch, stage).report
}
