//! The DFSPH constant-density solve (Bender and Koschier 2017, Algorithm 3; `docs/methods.md`
//! section 6), run in `project` on the predicted velocities `v* = u(n) + dt a`.

use super::kappa_solve::{KappaStage, StageSource, solve_kappa};
use super::{DfsphFields, DfsphParams, DfsphScratch};
use crate::iteration::StopRule;
use rayon::prelude::*;
use sph_core::{Real, SolveReport, StepContext};

/// Makes the predicted velocities density-preserving and applies the pressure acceleration
/// (the shared solve, [`solve_kappa`], then the physical pressure):
///
/// - Source: `s_i = 1 - rho_adv_i`, with the advected density
///   `rho_adv_i = rho_i / rho0 + dt sum_j V0 (v*_i - v*_j) . ∇W_ij + dt sum_b V_b (v*_i - v_b) . ∇W_ib`
///   taken with the boundary velocities `v_b`, measured in the first evaluation.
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
    let dt = ctx.dt;
    let tolerance_percent = params.max_density_error_percent;
    let stage = KappaStage {
        tau: dt * dt,
        source: StageSource::AdvectedDensity,
        field: fields.kappa,
        warm_start_factor: params.warm_start_fraction,
        rule: StopRule {
            min_iterations: params.min_iterations,
            max_iterations: params.max_iterations,
            tolerance: tolerance_percent as f64 * 0.01,
        },
        tolerance_percent,
        error_scale: 1.0,
    };
    let outcome = solve_kappa(ctx, params, scratch, stage);
    if outcome.solved {
        store_pressure(ctx, fields, scratch, divergence_dt_s);
    }
    outcome.report
}

/// The physical pressure `p_i = (kappa_i + kappa_v,i dt_v / dt) rho_i^2 / rho0` of the solved
/// `scratch.kappa` and the stored `kappa_v`, built in the (now free) source buffer, then stored
/// in the `pressure` field.
fn store_pressure(ctx: &mut StepContext<'_>, fields: DfsphFields, scratch: &mut DfsphScratch, divergence_dt_s: Real) {
    let rho0 = ctx.fluid.rest_density();
    let rho = &ctx.fluid.densities;
    let scale = divergence_dt_s / ctx.dt;
    let kappa_v = ctx.fluid.fields.scalar(fields.kappa_v);
    let kappa = &scratch.kappa;
    scratch.source.par_iter_mut().enumerate().for_each(|(i, p)| {
        *p = (kappa[i] + kappa_v[i] * scale) * rho[i] * rho[i] / rho0;
    });
    ctx.fluid
        .fields
        .scalar_mut(fields.pressure)
        .copy_from_slice(&scratch.source);
}
