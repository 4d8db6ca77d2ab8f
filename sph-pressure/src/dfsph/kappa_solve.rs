//! The one solve both DFSPH stages run (Bender and Koschier 2017, Algorithms 2 and 3, in the
//! robust form of `docs/methods.md` section 6): warm start, relaxed Jacobi iteration on
//! `tau (A kappa) = s` (`dfsph/jacobi.rs`), `v += dt a(kappa)`, and the unknown stored for the
//! next step's warm start.
//!
//! A stage (`dfsph/divergence_solve.rs`, `dfsph/density_solve.rs`) says only what is its own,
//! in a [`KappaStage`]: `tau`, the source, the warm-start factor, the field of its unknown, the
//! stopping rule and how its error is reported.

use super::jacobi::{DensitySource, KappaOperator, KappaSolve};
use super::{DfsphParams, DfsphScratch};
use crate::advection::DensityRate;
use crate::iteration::{StopRule, iterate};
use rayon::prelude::*;
use sph_core::{FieldId, Real, SolveReport, StepContext};

/// The right-hand side `s_i` of a stage.
pub(crate) enum StageSource<'s> {
    /// The density solve's `s_i = 1 - rho_adv_i` of the current (predicted) velocities,
    /// measured in the first evaluation's pass over the pairs ([`DensitySource`]).
    AdvectedDensity,
    /// Written by the stage into the source buffer (second argument, sized to the particle
    /// count) from the density rates `prepare` measured (`DfsphScratch::rates`, first
    /// argument), before the first evaluation: the divergence solve's source.
    FromRates(&'s dyn Fn(&[Real], &mut [Real])),
}

/// What one stage's solve is made of.
pub(crate) struct KappaStage<'s> {
    /// `dt^2` (density solve) or `dt` (divergence solve).
    pub tau: Real,
    /// The right-hand side.
    pub source: StageSource<'s>,
    /// The fluid field of the unknown: read for the warm start, written with the solution.
    pub field: FieldId,
    /// The warm start is `kappa = warm_start_factor * field`.
    pub warm_start_factor: Real,
    /// When the iteration stops, in the units of the iteration's error.
    pub rule: StopRule,
    /// The tolerance the report shows (percent of rho0).
    pub tolerance_percent: Real,
    /// The reported error is `100 * error * error_scale` percent of rho0: 1 for a
    /// compression, `dt` for a compression rate.
    pub error_scale: f64,
}

/// What [`solve_kappa`] did.
pub(crate) struct KappaOutcome {
    /// The stage's report.
    pub report: SolveReport,
    /// Whether it solved: false for an empty fluid or a `dt` that is not finite and positive,
    /// when velocities, fields and buffers are left as they were. When true the solution is
    /// also left in `DfsphScratch::kappa`, and the source buffer is free.
    pub solved: bool,
}

/// Runs `stage`'s solve on `ctx` in `scratch`'s buffers, with `params`' relaxation:
///
/// - `kappa = warm_start_factor * field` (the previous step's unknown);
/// - relaxed Jacobi sweeps
///   `kappa_i <- max(kappa_i - omega (s_i - tau (A kappa)_i) f_i / tau, 0)` until `rule` stops
///   them on the error `mean_i max(tau (A kappa)_i - s_i, 0)` of the current iterate
///   (`crate::iteration::iterate`);
/// - then `v_i += dt a_i(kappa)` with the accelerations of the iterate whose error was
///   measured, and `kappa` is stored in `field`.
pub(crate) fn solve_kappa(
    ctx: &mut StepContext<'_>,
    params: &DfsphParams,
    scratch: &mut DfsphScratch,
    stage: KappaStage<'_>,
) -> KappaOutcome {
    let n = ctx.fluid.len();
    let dt = ctx.dt;
    let tolerance_percent = stage.tolerance_percent;
    if n == 0 || !(dt.is_finite() && dt > 0.0) {
        return KappaOutcome {
            report: SolveReport {
                tolerance_percent,
                ..SolveReport::none()
            },
            solved: false,
        };
    }
    scratch.resize_solve_buffers(n);
    let v0 = ctx.fluid.rest_volume();

    let pending_source = match stage.source {
        StageSource::AdvectedDensity => Some(DensitySource {
            rate: DensityRate::new(ctx.neighbors, &ctx.fluid.velocities, ctx.boundary, v0),
            densities: &ctx.fluid.densities,
            rest_density: ctx.fluid.rest_density(),
            dt,
        }),
        StageSource::FromRates(fill) => {
            fill(&scratch.rates, &mut scratch.source);
            None
        }
    };

    let warm = stage.warm_start_factor;
    let stored = ctx.fluid.fields.scalar(stage.field);
    scratch
        .kappa
        .par_iter_mut()
        .zip(stored.par_iter())
        .for_each(|(k, &s)| *k = warm * s);

    let mut solve = KappaSolve {
        op: KappaOperator {
            neighbors: ctx.neighbors,
            gradient_sums: &scratch.gradient_sums,
            rest_volume: v0,
        },
        source: &mut scratch.source,
        pending_source,
        factors: &scratch.factors,
        tau: stage.tau,
        relaxation: params.relaxation_fraction,
        kappa: &mut scratch.kappa,
        accel: &mut scratch.accel,
        a_kappa: &mut scratch.a_kappa,
    };
    let outcome = iterate(stage.rule, &mut solve);

    ctx.fluid
        .velocities
        .par_iter_mut()
        .zip(scratch.accel.par_iter())
        .for_each(|(v, a)| *v += a * dt);
    ctx.fluid.fields.scalar_mut(stage.field).copy_from_slice(&scratch.kappa);

    KappaOutcome {
        report: SolveReport {
            iterations: outcome.iterations,
            error_percent: (outcome.error * stage.error_scale * 100.0) as Real,
            tolerance_percent,
            converged: outcome.converged,
        },
        solved: true,
    }
}
