//! The DFSPH constant-density solve (Bender and Koschier 2017, Algorithm 3; methods.md
//! section 6), run in `project` on the predicted velocities `v* = u(n) + dt a`.

use super::jacobi::{DensitySource, KappaOperator, KappaSolve};
use super::{DfsphFields, DfsphParams, DfsphScratch};
use crate::advection::DensityRate;
use crate::iteration::{StopRule, iterate};
use rayon::prelude::*;
use sph_core::{Real, SolveReport, StepContext};

/// Makes the predicted velocities density-preserving and applies the pressure acceleration.
///
/// - Source: `s_i = 1 - rho_adv_i`, with the advected density
///   `rho_adv_i = rho_i / rho0 + dt sum_j V0 (v*_i - v*_j) . ∇W_ij + dt sum_b V_b (v*_i - v_b) . ∇W_ib`
///   taken with the boundary velocities `v_b`.
/// - Warm start `kappa = warm_start_fraction * kappa(previous step)` (default one half).
/// - Relaxed Jacobi on `dt^2 (A kappa) = s` (see [`super::jacobi`]), clamped at zero, until
///   the mean predicted compression `mean_i max(dt^2 (A kappa)_i - s_i, 0)` is at most
///   `max_density_error_percent` % of rho0 after at least `min_iterations` sweeps, or
///   `max_iterations` sweeps.
/// - Then `v_i += dt a_i(kappa)`; `kappa` is stored for the next warm start, and the physical
///   pressure `p_i = (kappa_i + kappa_v,i dt_v / dt) rho_i^2 / rho0` goes to the `pressure`
///   field, where `kappa_v` is this step's divergence-solve unknown applied over `dt_v`
///   (`divergence_dt_s`, 0 when the divergence solve did not run): the pressure whose
///   impulse over `dt` equals the impulses of both solves of the step.
pub(crate) fn density_solve(
    ctx: &mut StepContext<'_>,
    params: &DfsphParams,
    fields: DfsphFields,
    scratch: &mut DfsphScratch,
    divergence_dt_s: Real,
) -> SolveReport {
    let n = ctx.fluid.len();
    let dt = ctx.dt;
    let tolerance_percent = params.max_density_error_percent;
    if n == 0 || !(dt.is_finite() && dt > 0.0) {
        return SolveReport {
            tolerance_percent,
            ..SolveReport::none()
        };
    }
    scratch.resize_solve_buffers(n);
    let rho0 = ctx.fluid.rest_density();
    let v0 = ctx.fluid.rest_volume();

    // The source s_i = 1 - rho_adv_i is measured in the first evaluation's pass over the pairs.
    let rate = DensityRate::new(ctx.neighbors, &ctx.fluid.velocities, ctx.boundary, v0);
    let rho = &ctx.fluid.densities;

    let warm = params.warm_start_fraction;
    let stored = ctx.fluid.fields.scalar(fields.kappa);
    scratch
        .kappa
        .par_iter_mut()
        .zip(stored.par_iter())
        .for_each(|(k, &s)| *k = warm * s);

    let mut solve = KappaSolve {
        op: KappaOperator {
            neighbors: ctx.neighbors,
            boundary_sums: &scratch.boundary_sums,
            rest_volume: v0,
        },
        source: &mut scratch.source,
        pending_source: Some(DensitySource {
            rate,
            densities: rho,
            rest_density: rho0,
            dt,
        }),
        factors: &scratch.factors,
        tau: dt * dt,
        relaxation: params.relaxation_fraction,
        kappa: &mut scratch.kappa,
        accel: &mut scratch.accel,
        a_kappa: &mut scratch.a_kappa,
    };
    let rule = StopRule {
        min_iterations: params.min_iterations,
        max_iterations: params.max_iterations,
        tolerance: tolerance_percent as f64 * 0.01,
    };
    let outcome = iterate(rule, &mut solve);

    ctx.fluid
        .velocities
        .par_iter_mut()
        .zip(scratch.accel.par_iter())
        .for_each(|(v, a)| *v += a * dt);
    ctx.fluid
        .fields
        .scalar_mut(fields.kappa)
        .copy_from_slice(&scratch.kappa);

    // The physical pressure, built in the (now free) source buffer, then stored.
    let scale = divergence_dt_s / dt;
    let kappa_v = ctx.fluid.fields.scalar(fields.kappa_v);
    let kappa = &scratch.kappa;
    scratch.source.par_iter_mut().enumerate().for_each(|(i, p)| {
        *p = (kappa[i] + kappa_v[i] * scale) * rho[i] * rho[i] / rho0;
    });
    ctx.fluid
        .fields
        .scalar_mut(fields.pressure)
        .copy_from_slice(&scratch.source);

    SolveReport {
        iterations: outcome.iterations,
        error_percent: (outcome.error * 100.0) as Real,
        tolerance_percent,
        converged: outcome.converged,
    }
}
