//! The vorticity loss as a correcting model reads it ([`LossReading`]): one pass shared by
//! MCVSPH, its full Biot-Savart baseline and VRSPH, so that the three read it alike
//! (`docs/methods.md` section 10.1).
//!
//! - `within_step` and `projected`: [`VorticityLoss`] at `observe` time, re-measured against
//!   `u(n+1)` when the correction runs for `projected`;
//! - `lagrangian`: the particles carry the field `carried_vorticity`, the vorticity predicted
//!   at the end of their previous step: `omega_next` (Eq. (18) integrated over the step,
//!   stretching and viscous diffusion included) plus the vorticity the correction added,
//!   `curl(u_corr)`. At the next `observe`, after the particles moved and the neighbour lists
//!   were rebuilt, the loss is that prediction minus `curl(u(n+1))` at the new positions.
//!   Counting the correction's own vorticity in the prediction keeps a restored vortex from
//!   reading as a loss of the opposite sign one step later. The scalar field
//!   `carried_vorticity_valid` is 1 where a prediction exists: particles that appear (an
//!   emitter) or the first step have none, and no loss.
//!
//! The carried fields follow reordering and removal as every registered field does.

use crate::correction_params::LossReading;
use crate::vorticity_loss::{LossRegion, VORTICITY_LOSS_FIELD, VorticityLoss};
use rayon::prelude::*;
use sph_core::operators::{BoundaryField, curl};
use sph_core::{Boundary, CorrectionStage, FieldId, Fluid, Neighborhood, Real, SimError, StepContext, Vec3};

/// The exported per-particle field holding the vorticity carried into the next step by the
/// Lagrangian reading (1/s).
pub const CARRIED_VORTICITY_FIELD: &str = "carried_vorticity";

/// The scalar field that is 1 where [`CARRIED_VORTICITY_FIELD`] holds a prediction, 0 where
/// the particle has none yet.
pub const CARRIED_VORTICITY_VALID_FIELD: &str = "carried_vorticity_valid";

/// The vorticity loss of one correcting model, read as its `loss` key says.
#[derive(Clone, Debug, Default)]
pub struct LossTracker {
    reading: LossReading,
    loss: VorticityLoss,
    loss_field: Option<FieldId>,
    carried_field: Option<FieldId>,
    valid_field: Option<FieldId>,
    /// Where the loss of this step is measured, if not everywhere.
    region: LossRegion,
    restricted: bool,
    correction_curl: Vec<Vec3>,
    /// Zeros, one per boundary particle: the walls' value of the correction.
    wall_zeros: Vec<Vec3>,
    observed_step: Option<u64>,
}

impl LossTracker {
    /// A tracker for `reading`, with empty buffers.
    pub fn new(reading: LossReading) -> Self {
        let loss = if reading == LossReading::WithinStep {
            // Nothing but the loss is read after the pass.
            VorticityLoss::loss_only()
        } else {
            VorticityLoss::new()
        };
        Self {
            reading,
            loss,
            ..Self::default()
        }
    }

    /// The reading.
    pub fn reading(&self) -> LossReading {
        self.reading
    }

    /// Registers the exported `vorticity_loss` field and, for the Lagrangian reading, the
    /// carried vorticity and its validity flag.
    pub fn register_fields(&mut self, fluid: &mut Fluid) -> Result<(), SimError> {
        self.loss_field = Some(fluid.register_vector_field(VORTICITY_LOSS_FIELD)?);
        if self.reading == LossReading::Lagrangian {
            self.carried_field = Some(fluid.register_vector_field(CARRIED_VORTICITY_FIELD)?);
            self.valid_field = Some(fluid.register_scalar_field(CARRIED_VORTICITY_VALID_FIELD)?);
        }
        Ok(())
    }

    /// At `observe` time (`u(n)`, the non-pressure accelerations and `dt` known): the
    /// within-step loss and `omega_next`; for the Lagrangian reading the loss becomes the
    /// carried vorticity minus `curl(u(n))`.
    pub fn observe(&mut self, ctx: &StepContext<'_>) {
        self.observe_around(ctx, None);
    }

    /// [`observe`](Self::observe), measuring the loss only around the particles whose
    /// `flags` exceed 1/2 (a Monte Carlo estimator's samples, [`LossRegion::around`]) when
    /// `flags` is given and the reading allows it: the Lagrangian reading carries a
    /// prediction on every particle and is measured everywhere.
    pub fn observe_around(&mut self, ctx: &StepContext<'_>, flags: Option<&[Real]>) {
        self.restricted = false;
        if let Some(flags) = flags
            && self.reading != LossReading::Lagrangian
            && flags.len() == ctx.fluid.len()
        {
            self.region.around(flags, ctx.neighbors);
            self.restricted = true;
        }
        let region = self.restricted.then_some(&self.region);
        self.loss.compute_in(ctx, region);
        if let (Some(carried), Some(valid)) = (self.carried_field, self.valid_field) {
            let fields = &ctx.fluid.fields;
            self.loss
                .read_against_carried(fields.vector(carried), fields.scalar(valid));
        }
        self.observed_step = Some(ctx.step);
    }

    /// The loss the correction of this step restores, with the correction at `stage`:
    /// re-measured against the current velocities first for the projected reading, and
    /// exported as `vorticity_loss`. Fails when `observe` did not run this step (`model`
    /// names the caller in the error).
    pub fn loss_for_correction(
        &mut self,
        ctx: &mut StepContext<'_>,
        model: &'static str,
        stage: CorrectionStage,
    ) -> Result<&[Vec3], SimError> {
        if self.observed_step != Some(ctx.step) || self.loss.loss().len() != ctx.fluid.len() {
            return Err(SimError::invalid(
                model,
                "correct_velocities without a vorticity loss of this step",
                "observe must run earlier in the same step",
            ));
        }
        if self.reading.remeasures_at(stage) {
            let region = self.restricted.then_some(&self.region);
            self.loss
                .remeasure_against(ctx.fluid, ctx.boundary, ctx.neighbors, &ctx.fluid.velocities, region);
        }
        if let Some(field) = self.loss_field {
            ctx.fluid.fields.vector_mut(field).copy_from_slice(self.loss.loss());
        }
        Ok(self.loss.loss())
    }

    /// After the correction `applied` (m/s, one per fluid particle, what was added to the
    /// velocities) at the positions of this step: the Lagrangian reading stores
    /// `omega_next + curl(applied)` as the carried vorticity, the curl with the walls' terms
    /// `applied_i x sum_b f_b V_b grad W_ib` (the correction is zero on the walls), as the
    /// next step's `curl(u)` will see it. Other readings do nothing.
    pub fn after_correction(
        &mut self,
        fluid: &mut Fluid,
        boundary: &Boundary,
        neighbors: &Neighborhood,
        applied: &[Vec3],
    ) {
        let (Some(carried), Some(valid)) = (self.carried_field, self.valid_field) else {
            return;
        };
        let n = fluid.len();
        debug_assert_eq!(applied.len(), n, "one correction per fluid particle");
        if applied.len() != n || self.loss.predicted_vorticity().len() != n {
            // Cannot happen after `loss_for_correction` of this step; carry nothing rather
            // than a stale prediction.
            fluid.fields.scalar_mut(valid).fill(0.0);
            return;
        }
        self.correction_curl.resize(n, Vec3::zeros());
        self.wall_zeros.resize(boundary.len(), Vec3::zeros());
        let walls = BoundaryField {
            values: &self.wall_zeros,
            ..BoundaryField::velocities(boundary)
        };
        curl(fluid, neighbors, applied, Some(walls), &mut self.correction_curl);
        let predicted = self.loss.predicted_vorticity();
        fluid
            .fields
            .vector_mut(carried)
            .par_iter_mut()
            .zip(predicted.par_iter().zip(self.correction_curl.par_iter()))
            .for_each(|(c, (next, added))| *c = next + added);
        fluid.fields.scalar_mut(valid).fill(1.0);
    }

    /// The loss of the last reading (1/s).
    pub fn loss(&self) -> &[Vec3] {
        self.loss.loss()
    }
}
