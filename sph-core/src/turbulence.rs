//! The turbulence-model plugin trait, and the model that does nothing.

use crate::context::{InitContext, StepContext};
use crate::error::SimError;

/// Where a model's velocity correction is applied relative to the pressure projection.
///
/// In scene JSON it is written `"after_projection"` or `"before_projection"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CorrectionStage {
    /// After the projection (MCVSPH Alg. 2 of Ye et al.; the default).
    #[default]
    AfterProjection,
    /// Before the projection (the authors' public code applies MCVSPH there).
    BeforeProjection,
}

/// A turbulence model (MCVSPH, micropolar, VRSPH, confinement, or a downstream one).
///
/// Per step the simulation calls [`add_accelerations`](Self::add_accelerations) with the
/// other non-pressure accelerations, [`observe`](Self::observe) once `u(n)`, `a` and `dt`
/// are known (before the velocity prediction), and
/// [`correct_velocities`](Self::correct_velocities) before or after the projection as
/// [`correction_stage`](Self::correction_stage) says. State that must follow reordering and
/// removal is registered as fields on the fluid in [`init`](Self::init); exporters write
/// every registered field by name.
pub trait TurbulenceModel: Send + std::fmt::Debug {
    /// The model's registry name (`none`, `mcvsph`, ...).
    fn name(&self) -> &'static str;

    /// Once, before the first step (register fields, draw samples).
    fn init(&mut self, _ctx: &mut InitContext<'_>) -> Result<(), SimError> {
        Ok(())
    }

    /// Adds the model's own accelerations to `fluid.accelerations` (micropolar, confinement).
    fn add_accelerations(&mut self, _ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        Ok(())
    }

    /// Sees `u(n)` (`fluid.velocities`), the non-pressure accelerations and this step's `dt`
    /// (MCVSPH and VRSPH evaluate the vorticity loss here, Alg. 1).
    fn observe(&mut self, _ctx: &StepContext<'_>) -> Result<(), SimError> {
        Ok(())
    }

    /// Where [`correct_velocities`](Self::correct_velocities) runs.
    fn correction_stage(&self) -> CorrectionStage {
        CorrectionStage::AfterProjection
    }

    /// Corrects `fluid.velocities` (MCVSPH Eq. 29, VRSPH).
    fn correct_velocities(&mut self, _ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        Ok(())
    }

    /// Named counters of the last step (for example skipped corrections, or seconds spent
    /// per phase), read by runners after the step; not called inside the step.
    fn counters(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }

    /// Writes the state the model keeps from one step to the next outside the fluid's
    /// registered fields (which checkpoints carry with the fluid): random-number generators,
    /// sample sets, step counters. A checkpoint stores the bytes; after a resume
    /// [`restore_state`](Self::restore_state) reads them into a model built from the same
    /// parameters, and the run continues bit for bit. Stateless models keep the default,
    /// which writes nothing.
    fn save_state(&self, _out: &mut crate::StateWriter) -> Result<(), SimError> {
        Ok(())
    }

    /// Reads what [`save_state`](Self::save_state) wrote, after [`init`](Self::init) on the
    /// restored fluid; bytes left unread make the resume fail with
    /// [`SimError::Checkpoint`].
    fn restore_state(&mut self, _state: &mut crate::StateReader<'_>) -> Result<(), SimError> {
        Ok(())
    }
}

/// No turbulence model: the pipeline has no special case for "none".
#[derive(Clone, Copy, Debug, Default)]
pub struct NoTurbulence;

impl TurbulenceModel for NoTurbulence {
    fn name(&self) -> &'static str {
        "none"
    }
}
