//! What the two vortex-particle models share (MCVSPH and its full Biot-Savart baseline):
//! the vorticity loss taken at `observe` time, the vortex particles with their summation,
//! the correction buffer, the exported `vorticity_loss` field and the phase timers.

use crate::biot_savart::{BiotSavartSummation, MonteCarloBiotSavart, VortexVolume};
use crate::correction::add_correction;
use crate::correction_params::{LossVelocity, VortexCorrectionParams};
use crate::vorticity_loss::{VORTICITY_LOSS_FIELD, VorticityLoss};
use sph_core::{CubicSpline, FieldId, Fluid, Neighborhood, Real, SimError, StepContext, Vec3};
use std::time::Instant;

/// Seconds and counts of the last step's phases.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct PhaseCounters {
    pub(crate) loss_s: f64,
    pub(crate) smoothing_s: f64,
    pub(crate) biot_savart_s: f64,
    pub(crate) limited: usize,
    pub(crate) interactions: f64,
}

/// The loss, the vortex particles and the correction of one vortex-particle model.
#[derive(Debug)]
pub(crate) struct VortexCorrector {
    loss: VorticityLoss,
    biot_savart: MonteCarloBiotSavart,
    correction: Vec<Vec3>,
    loss_field: Option<FieldId>,
    loss_step: Option<u64>,
    pub(crate) counters: PhaseCounters,
}

impl VortexCorrector {
    pub(crate) fn new(summation: Box<dyn BiotSavartSummation>) -> Self {
        Self {
            loss: VorticityLoss::new(),
            biot_savart: MonteCarloBiotSavart::new(summation),
            correction: Vec::new(),
            loss_field: None,
            loss_step: None,
            counters: PhaseCounters::default(),
        }
    }

    pub(crate) fn summation_name(&self) -> &'static str {
        self.biot_savart.summation_name()
    }

    /// Registers the exported `vorticity_loss` field.
    pub(crate) fn register_fields(&mut self, fluid: &mut Fluid) -> Result<(), SimError> {
        self.loss_field = Some(fluid.register_vector_field(VORTICITY_LOSS_FIELD)?);
        Ok(())
    }

    /// Alg. 1: the vorticity loss from `u(n)`, `a` and `dt` (timed).
    pub(crate) fn observe(&mut self, ctx: &StepContext<'_>) {
        let started = Instant::now();
        self.loss.compute(ctx);
        self.loss_step = Some(ctx.step);
        self.counters.loss_s = started.elapsed().as_secs_f64();
    }

    /// The last correction (m/s), signed as it is added.
    pub(crate) fn correction(&self) -> &[Vec3] {
        &self.correction
    }

    /// `sign x` the Biot-Savart velocity of vortex particles at `samples` carrying the
    /// smoothed `loss` with the given volumes, at every fluid particle (timed per phase).
    pub(crate) fn correction_for_loss(
        &mut self,
        fluid: &Fluid,
        nb: &Neighborhood,
        kernel: &CubicSpline,
        loss: &[Vec3],
        samples: &[u32],
        volume: VortexVolume,
        core_radius_m: Real,
        sign: Real,
    ) -> Result<&[Vec3], SimError> {
        let n = fluid.len();
        let started = Instant::now();
        self.biot_savart
            .build_vortices(fluid, nb, kernel.w_zero(), loss, samples, volume)?;
        let smoothed = Instant::now();
        self.correction.resize(n, Vec3::zeros());
        self.biot_savart
            .velocities(&fluid.positions, core_radius_m, &mut self.correction);
        if sign != 1.0 {
            self.correction.iter_mut().for_each(|c| *c *= sign);
        }
        self.counters.smoothing_s = (smoothed - started).as_secs_f64();
        self.counters.biot_savart_s = smoothed.elapsed().as_secs_f64();
        self.counters.interactions = n as f64 * samples.len() as f64;
        Ok(&self.correction)
    }

    /// The step's correction (Eq. (29)) as the shared parameter blocks say: checks that
    /// `observe` ran this step, re-measures the loss against the current velocities when
    /// `loss_against` asks for the projected velocity (`omega_next - curl(u(n+1))`, with
    /// `omega_next` from `observe`), exports the loss, computes the correction from it with
    /// `params`' core radius and sign, and adds it (with `params`' limiter).
    pub(crate) fn correct_step(
        &mut self,
        ctx: &mut StepContext<'_>,
        model: &'static str,
        samples: &[u32],
        volume: VortexVolume,
        params: &VortexCorrectionParams,
        loss_against: LossVelocity,
    ) -> Result<(), SimError> {
        let n = ctx.fluid.len();
        if self.loss_step != Some(ctx.step) || self.loss.loss().len() != n {
            return Err(SimError::invalid(
                model,
                "correct_velocities without a vorticity loss of this step",
                "observe must run earlier in the same step",
            ));
        }
        if loss_against.remeasures_at(params.stage) {
            self.loss
                .remeasure_against(ctx.fluid, ctx.boundary, ctx.neighbors, &ctx.fluid.velocities);
        }
        let core_radius_m = params.core_radius(ctx.fluid.particle_spacing());
        if let Some(field) = self.loss_field {
            ctx.fluid.fields.vector_mut(field).copy_from_slice(self.loss.loss());
        }
        let loss = std::mem::take(&mut self.loss);
        let result = self
            .correction_for_loss(
                ctx.fluid,
                ctx.neighbors,
                ctx.kernel,
                loss.loss(),
                samples,
                volume,
                core_radius_m,
                params.sign.factor(),
            )
            .map(|_| ());
        self.loss = loss;
        result?;
        self.counters.limited = add_correction(&mut ctx.fluid.velocities, &self.correction, 1.0, params.limiter);
        Ok(())
    }
}
