//! What the two vortex-particle models share (MCVSPH and its full Biot-Savart baseline):
//! the vorticity loss as the `loss` key reads it, the vortex particles with their summation,
//! the correction buffer, the exported `vorticity_loss` field and the phase timers.

use crate::biot_savart::{BiotSavartSummation, MonteCarloBiotSavart, VortexVolume};
use crate::correction::add_correction;
use crate::correction_params::{LossReading, VortexCorrectionParams};
use crate::loss_reading::LossTracker;
use sph_core::{CubicSpline, Fluid, Neighborhood, Real, SimError, StepContext, Vec3};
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
    loss: LossTracker,
    biot_savart: MonteCarloBiotSavart,
    correction: Vec<Vec3>,
    pub(crate) counters: PhaseCounters,
}

impl VortexCorrector {
    pub(crate) fn new(summation: Box<dyn BiotSavartSummation>, reading: LossReading) -> Self {
        Self {
            loss: LossTracker::new(reading),
            biot_savart: MonteCarloBiotSavart::new(summation),
            correction: Vec::new(),
            counters: PhaseCounters::default(),
        }
    }

    pub(crate) fn summation_name(&self) -> &'static str {
        self.biot_savart.summation_name()
    }

    /// Registers the exported `vorticity_loss` field (and the Lagrangian reading's carried
    /// vorticity).
    pub(crate) fn register_fields(&mut self, fluid: &mut Fluid) -> Result<(), SimError> {
        self.loss.register_fields(fluid)
    }

    /// Alg. 1: the vorticity loss from `u(n)`, `a` and `dt`, read as `loss` says (timed).
    /// With `flags`, the loss is measured only around the particles they mark (a Monte Carlo
    /// estimator's samples; [`LossTracker::observe_around`]).
    pub(crate) fn observe(&mut self, ctx: &StepContext<'_>, flags: Option<&[Real]>) {
        let started = Instant::now();
        self.loss.observe_around(ctx, flags);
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
            .build_vortices(fluid, nb, kernel, loss, samples, volume)?;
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

    /// The step's correction (Eq. (29)) as the shared parameter blocks say: the loss as the
    /// `loss` key reads it (checked to be this step's, re-measured against `u(n+1)` for the
    /// projected reading, exported), the correction from it with `params`' core radius and
    /// sign, added with `params`' limiter; the Lagrangian reading then carries the
    /// prediction plus the added correction's vorticity into the next step.
    pub(crate) fn correct_step(
        &mut self,
        ctx: &mut StepContext<'_>,
        model: &'static str,
        samples: &[u32],
        volume: VortexVolume,
        params: &VortexCorrectionParams,
    ) -> Result<(), SimError> {
        let core_radius_m =
            params.core_radius(ctx.fluid.particle_spacing(), volume.typical_m3(ctx.fluid.rest_volume()));
        let mut tracker = std::mem::take(&mut self.loss);
        let result = tracker.loss_for_correction(ctx, model, params.stage).and_then(|loss| {
            self.correction_for_loss(
                ctx.fluid,
                ctx.neighbors,
                ctx.kernel,
                loss,
                samples,
                volume,
                core_radius_m,
                params.sign.factor(),
            )
            .map(|_| ())
        });
        if result.is_ok() {
            self.counters.limited = add_correction(&mut ctx.fluid.velocities, &mut self.correction, params.limiter);
            tracker.after_correction(ctx.fluid, ctx.boundary, ctx.neighbors, &self.correction);
        }
        self.loss = tracker;
        result
    }
}
