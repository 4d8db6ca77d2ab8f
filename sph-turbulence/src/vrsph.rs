//! Vorticity refinement, VRSPH (Liu et al., CGF 2021; `docs/methods.md` section 8): the
//! vorticity loss of MCVSPH (Ye et al. 2024, Alg. 1; the shared [`VorticityLoss`](crate::vorticity_loss::VorticityLoss)) is turned
//! into a velocity through a stream function truncated to the kernel support,
//!
//! `psi_i = (1 / 4 pi) sum_j V_j loss_j / (|x_ij| + 0.1 h)` (fluid neighbours `j != i`, as
//! every sum of `docs/methods.md` that does not name its self term),
//!
//! and the correction `dv_i = alpha sum_j V_j (psi_i - psi_j) x grad W_ij = alpha curl(psi)_i`
//! (sph-core's curl, `+curl`) is added after the projection. Its locality, the Biot-Savart
//! sum cut at `h`, is what Ye et al. blame for clumping.
//!
//! The loss is read as the shared key `loss` ([`LossReading`]) says. Liu et al. carry the
//! vorticity with the particles across the step (the vorticity transport equation evolved on
//! the particles, compared with the curl of the velocity at their new positions), which is
//! the `lagrangian` reading and the default here; `within_step` is Ye et al.'s Alg. 1, the
//! form this model had before (and the MCVSPH authors' code), kept for comparison:
//!
//! ```json
//! {"type": "vrsph", "gain": 1.0, "loss": "lagrangian"}
//! ```

use crate::correction_params::LossReading;
use crate::loss_reading::LossTracker;
use crate::validation::non_negative;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sph_core::operators::curl;
use sph_core::real::PI;
use sph_core::{
    CorrectionStage, CubicSpline, FieldId, Fluid, InitContext, Neighborhood, Real, SimError, StepContext,
    TurbulenceModel, Vec3,
};
use std::time::Instant;

/// The name of the exported stream-function field (m^2/s).
pub const STREAM_FUNCTION_FIELD: &str = "stream_function";

/// The parameters of [`VorticityRefinementModel`] (Liu et al. 2021). Unknown keys are errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VorticityRefinementParams {
    /// The gain `alpha` of the correction (dimensionless, >= 0). Default 1.0: Liu et al.'s
    /// and the MCVSPH paper's falling-column comparison (their figures use 1.0 and 1.2).
    pub gain: Real,
    /// How the vorticity loss is read (JSON key `loss`). Default
    /// [`Lagrangian`](LossReading::Lagrangian), Liu et al.'s: the vorticity carried across
    /// the step minus the curl at the new positions; [`WithinStep`](LossReading::WithinStep)
    /// is Ye et al.'s Alg. 1, [`Projected`](LossReading::Projected) re-measures it against
    /// `u(n+1)` (the correction always runs after the projection).
    pub loss: LossReading,
}

impl Default for VorticityRefinementParams {
    fn default() -> Self {
        Self {
            gain: 1.0,
            loss: LossReading::Lagrangian,
        }
    }
}

impl VorticityRefinementParams {
    /// Checks every value; errors name `{path}.{field}` and the allowed range.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        non_negative(path, "gain", self.gain)?;
        self.loss.validate(CorrectionStage::AfterProjection, path)
    }
}

/// VRSPH: the vorticity loss restored through a kernel-truncated stream function.
#[derive(Debug)]
pub struct VorticityRefinementModel {
    params: VorticityRefinementParams,
    loss: LossTracker,
    psi: Vec<Vec3>,
    correction: Vec<Vec3>,
    psi_field: Option<FieldId>,
    loss_s: f64,
    correction_s: f64,
}

impl Default for VorticityRefinementModel {
    fn default() -> Self {
        let params = VorticityRefinementParams::default();
        Self {
            loss: LossTracker::new(params.loss),
            params,
            psi: Vec::new(),
            correction: Vec::new(),
            psi_field: None,
            loss_s: 0.0,
            correction_s: 0.0,
        }
    }
}

impl VorticityRefinementModel {
    /// The registry name.
    pub const NAME: &'static str = "vrsph";

    /// The model; fails on parameters out of range.
    pub fn new(params: VorticityRefinementParams) -> Result<Self, SimError> {
        params.validate(Self::NAME)?;
        Ok(Self {
            loss: LossTracker::new(params.loss),
            params,
            ..Self::default()
        })
    }

    /// The parameters.
    pub fn params(&self) -> &VorticityRefinementParams {
        &self.params
    }

    /// The stream function of the last correction (m^2/s).
    pub fn stream_function(&self) -> &[Vec3] {
        &self.psi
    }

    /// The correction `alpha curl(psi)` for an explicit vorticity loss (1/s, one value per
    /// fluid particle), as [`correct_velocities`](TurbulenceModel::correct_velocities) adds it.
    pub fn correction_for_loss(
        &mut self,
        fluid: &Fluid,
        neighbors: &Neighborhood,
        kernel: &CubicSpline,
        loss: &[Vec3],
    ) -> Result<&[Vec3], SimError> {
        let n = fluid.len();
        if loss.len() != n || neighbors.fluid.num_particles() != n {
            return Err(SimError::invalid(
                Self::NAME,
                format!("{} loss values", loss.len()),
                format!("one per fluid particle ({n})"),
            ));
        }
        // `V_j = m / rho_j`, cached with the densities.
        let (vol, x) = (&fluid.volumes, &fluid.positions);
        let regulariser = 0.1 * kernel.support_radius();
        self.psi.resize(n, Vec3::zeros());
        self.psi.par_iter_mut().enumerate().for_each(|(i, p)| {
            let mut s = Vec3::zeros();
            for k in neighbors.fluid.range(i) {
                let j = neighbors.fluid.indices[k] as usize;
                s += loss[j] * (vol[j] / ((x[i] - x[j]).norm() + regulariser));
            }
            *p = s * (1.0 / (4.0 * PI));
        });
        self.correction.resize(n, Vec3::zeros());
        curl(fluid, neighbors, &self.psi, None, &mut self.correction);
        let gain = self.params.gain;
        self.correction.par_iter_mut().for_each(|c| *c *= gain);
        Ok(&self.correction)
    }
}

impl TurbulenceModel for VorticityRefinementModel {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    /// Registers the exported `vorticity_loss` and `stream_function` fields (and the
    /// Lagrangian reading's carried vorticity).
    fn init(&mut self, ctx: &mut InitContext<'_>) -> Result<(), SimError> {
        self.loss.register_fields(ctx.fluid)?;
        self.psi_field = Some(ctx.fluid.register_vector_field(STREAM_FUNCTION_FIELD)?);
        Ok(())
    }

    /// The vorticity loss (step 1 of `docs/methods.md` section 8), read as `loss` says.
    fn observe(&mut self, ctx: &StepContext<'_>) -> Result<(), SimError> {
        let started = Instant::now();
        self.loss.observe(ctx);
        self.loss_s = started.elapsed().as_secs_f64();
        Ok(())
    }

    /// `v_i += alpha curl(psi)_i` after the projection, from the loss as
    /// [`VorticityRefinementParams::loss`] reads it; the Lagrangian reading then carries the
    /// prediction plus the correction's vorticity into the next step.
    fn correct_velocities(&mut self, ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        let started = Instant::now();
        let stage = self.correction_stage();
        let mut tracker = std::mem::take(&mut self.loss);
        let result = tracker.loss_for_correction(ctx, Self::NAME, stage).and_then(|loss| {
            self.correction_for_loss(ctx.fluid, ctx.neighbors, ctx.kernel, loss)
                .map(|_| ())
        });
        if result.is_ok() {
            if let Some(f) = self.psi_field {
                ctx.fluid.fields.vector_mut(f).copy_from_slice(&self.psi);
            }
            ctx.fluid
                .velocities
                .par_iter_mut()
                .zip(self.correction.par_iter())
                .for_each(|(v, c)| *v += c);
            tracker.after_correction(ctx.fluid, ctx.boundary, ctx.neighbors, &self.correction);
        }
        self.loss = tracker;
        self.correction_s = started.elapsed().as_secs_f64();
        result
    }

    /// `vorticity_loss_s` and `correction_s` (seconds of the last step).
    fn counters(&self) -> Vec<(&'static str, f64)> {
        vec![("vorticity_loss_s", self.loss_s), ("correction_s", self.correction_s)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_gain_is_refused() {
        let err = VorticityRefinementModel::new(VorticityRefinementParams {
            gain: -1.0,
            ..Default::default()
        })
        .unwrap_err()
        .to_string();
        assert!(err.contains("vrsph.gain"), "{err}");
        assert!(serde_json::from_str::<VorticityRefinementParams>(r#"{"alpha": 1}"#).is_err());
        assert!(serde_json::from_str::<VorticityRefinementParams>(r#"{"loss": "u_bar"}"#).is_err());
        assert!(
            serde_json::from_str::<VorticityRefinementParams>(r#"{"loss_against": "predicted_velocity"}"#).is_err()
        );
    }

    #[test]
    fn defaults_are_liu_et_al_s_and_round_trip() {
        let p = VorticityRefinementParams::default();
        assert_eq!(p.gain, 1.0);
        assert_eq!(p.loss, LossReading::Lagrangian);
        let json = serde_json::to_value(&p).unwrap();
        assert_eq!(json, serde_json::json!({"gain": 1.0, "loss": "lagrangian"}));
        assert_eq!(serde_json::from_value::<VorticityRefinementParams>(json).unwrap(), p);
        let projected: VorticityRefinementParams = serde_json::from_str(r#"{"loss": "projected"}"#).unwrap();
        assert_eq!(projected.gain, 1.0);
        projected.validate("turbulence").unwrap();
    }
}
