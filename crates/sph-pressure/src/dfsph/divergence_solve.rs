//! The DFSPH divergence-free solve (Bender and Koschier 2017, Algorithm 2; methods.md
//! section 6), run in `correct_divergence` on `u(n)` at the start of the step.

use super::jacobi::{KappaOperator, KappaSolve};
use super::{DfsphFields, DfsphParams, DfsphScratch};
use crate::iteration::{StopRule, iterate};
use rayon::prelude::*;
use sph_core::{Real, SolveReport, StepContext};

/// Removes the compressive part of the velocity divergence and applies the pressure
/// acceleration.
///
/// - Source: `s_i = -max(D_i, 0)` with the density rate
///   `D_i = sum_j V0 (v_i - v_j) . ∇W_ij + sum_b V_b (v_i - v_b) . ∇W_ib` (1/s): only
///   compression counts, and particles with fewer than `divergence_min_neighbors` neighbours
///   (fluid and boundary; default 20, for 3D) get no source, because their rate is dominated by
///   the particle deficiency at the free surface. `D_i` comes from `prepare`
///   (`compute_factors_and_rates`), measured on the same `u(n)` in the pass of the factors.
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
    let n = ctx.fluid.len();
    let dt = ctx.dt;
    let tolerance_percent = params.max_divergence_error_percent;
    if n == 0 || !(dt.is_finite() && dt > 0.0) {
        return SolveReport {
            tolerance_percent,
            ..SolveReport::none()
        };
    }
    scratch.resize_solve_buffers(n);
    let v0 = ctx.fluid.rest_volume();
    let nb = ctx.neighbors;

    // The density rate of u(n) was measured in `prepare`, in the pass of the factors, on
    // these same velocities (`correct_divergence` reruns `prepare` when it was not).
    let min_neighbors = params.divergence_min_neighbors as usize;
    let rates = &scratch.rates;
    scratch.source.par_iter_mut().enumerate().for_each(|(i, s)| {
        *s = if nb.fluid.count(i) + nb.boundary.count(i) < min_neighbors {
            0.0
        } else {
            -rates[i].max(0.0)
        };
    });

    let warm = params.warm_start_fraction * if previous_dt_s > 0.0 { previous_dt_s / dt } else { 1.0 };
    let stored = ctx.fluid.fields.scalar(fields.kappa_v);
    scratch
        .kappa
        .par_iter_mut()
        .zip(stored.par_iter())
        .for_each(|(k, &s)| *k = warm * s);

    let mut solve = KappaSolve {
        op: KappaOperator {
            neighbors: nb,
            boundary_sums: &scratch.boundary_sums,
            rest_volume: v0,
        },
        source: &mut scratch.source,
        pending_source: None,
        factors: &scratch.factors,
        tau: dt,
        relaxation: params.relaxation_fraction,
        kappa: &mut scratch.kappa,
        accel: &mut scratch.accel,
        a_kappa: &mut scratch.a_kappa,
    };
    let rule = StopRule {
        min_iterations: params.min_divergence_iterations,
        max_iterations: params.max_divergence_iterations,
        tolerance: tolerance_percent as f64 * 0.01 / dt as f64,
    };
    let outcome = iterate(rule, &mut solve);

    ctx.fluid
        .velocities
        .par_iter_mut()
        .zip(scratch.accel.par_iter())
        .for_each(|(v, a)| *v += a * dt);
    ctx.fluid
        .fields
        .scalar_mut(fields.kappa_v)
        .copy_from_slice(&scratch.kappa);

    SolveReport {
        iterations: outcome.iterations,
        error_percent: (outcome.error * dt as f64 * 100.0) as Real,
        tolerance_percent,
        converged: outcome.converged,
    }
}
