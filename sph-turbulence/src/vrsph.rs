//! Vorticity refinement, VRSPH (Liu et al., CGF 2021; `docs/methods.md` section 8): the
//! vorticity loss of MCVSPH (Ye et al. 2024, Alg. 1; the shared [`VorticityLoss`]) is turned
//! into a velocity through a stream function truncated to the kernel support,
//!
//! `psi_i = (1 / 4 pi) sum_j V_j loss_j / (|x_ij| + 0.1 h)` (fluid neighbours `j != i`, as
//! every sum of `docs/methods.md` that does not name its self term),
//!
//! and the correction `dv_i = alpha sum_j V_j (psi_i - psi_j) x grad W_ij = alpha curl(psi)_i`
//! (sph-core's curl, `+curl`) is added after the projection. Its locality, the Biot-Savart
//! sum cut at `h`, is what Ye et al. blame for clumping.
//!
//! The loss is read as for MCVSPH (the shared key `loss_against`, [`LossVelocity`]):
//!
//! ```json
//! {"type": "vrsph", "gain": 1.0, "loss_against": "predicted_velocity"}
//! ```

use crate::correction_params::LossVelocity;
use crate::validation::non_negative;
use crate::vorticity_loss::{VORTICITY_LOSS_FIELD, VorticityLoss};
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
    /// The velocity the vorticity loss of Ye et al.'s Alg. 1 is measured against, as for
    /// MCVSPH. Default [`PredictedVelocity`](LossVelocity::PredictedVelocity), `u_bar`; with
    /// [`ProjectedVelocity`](LossVelocity::ProjectedVelocity) it is re-measured against
    /// `u(n+1)` when the correction runs (always after the projection).
    pub loss_against: LossVelocity,
}

impl Default for VorticityRefinementParams {
    fn default() -> Self {
        Self {
            gain: 1.0,
            loss_against: LossVelocity::PredictedVelocity,
        }
    }
}

impl VorticityRefinementParams {
    /// Checks every value; errors name `{path}.{field}` and the allowed range.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        non_negative(path, "gain", self.gain)?;
        self.loss_against.validate(CorrectionStage::AfterProjection, path)
    }
}

/// VRSPH: the vorticity loss restored through a kernel-truncated stream function.
#[derive(Debug, Default)]
pub struct VorticityRefinementModel {
    params: VorticityRefinementParams,
    loss: VorticityLoss,
    psi: Vec<Vec3>,
    correction: Vec<Vec3>,
    loss_field: Option<FieldId>,
    psi_field: Option<FieldId>,
    loss_step: Option<u64>,
    loss_s: f64,
    correction_s: f64,
}

impl VorticityRefinementModel {
    /// The registry name.
    pub const NAME: &'static str = "vrsph";

    /// The model; fails on parameters out of range.
    pub fn new(params: VorticityRefinementParams) -> Result<Self, SimError> {
        params.validate(Self::NAME)?;
        Ok(Self {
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
        let m = fluid.particle_mass();
        let rho = &fluid.densities;
        let x = &fluid.positions;
        let regulariser = 0.1 * kernel.support_radius();
        self.psi.resize(n, Vec3::zeros());
        self.psi.par_iter_mut().enumerate().for_each(|(i, p)| {
            let mut s = Vec3::zeros();
            for k in neighbors.fluid.range(i) {
                let j = neighbors.fluid.indices[k] as usize;
                s += loss[j] * ((m / rho[j]) / ((x[i] - x[j]).norm() + regulariser));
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

    /// Registers the exported `vorticity_loss` and `stream_function` fields.
    fn init(&mut self, ctx: &mut InitContext<'_>) -> Result<(), SimError> {
        self.loss_field = Some(ctx.fluid.register_vector_field(VORTICITY_LOSS_FIELD)?);
        self.psi_field = Some(ctx.fluid.register_vector_field(STREAM_FUNCTION_FIELD)?);
        Ok(())
    }

    /// The vorticity loss of Ye et al.'s Alg. 1 (step 1 of `docs/methods.md` section 8).
    fn observe(&mut self, ctx: &StepContext<'_>) -> Result<(), SimError> {
        let started = Instant::now();
        self.loss.compute(ctx);
        self.loss_step = Some(ctx.step);
        self.loss_s = started.elapsed().as_secs_f64();
        Ok(())
    }

    /// `v_i += alpha curl(psi)_i` after the projection; the loss is re-measured against
    /// `u(n+1)` first if [`VorticityRefinementParams::loss_against`] says so.
    fn correct_velocities(&mut self, ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        if self.loss_step != Some(ctx.step) {
            return Err(SimError::invalid(
                Self::NAME,
                "correct_velocities without a vorticity loss of this step",
                "observe must run earlier in the same step",
            ));
        }
        let started = Instant::now();
        if self.params.loss_against.remeasures_at(self.correction_stage()) {
            self.loss
                .remeasure_against(ctx.fluid, ctx.boundary, ctx.neighbors, &ctx.fluid.velocities);
        }
        let loss = std::mem::take(&mut self.loss);
        let result = self
            .correction_for_loss(ctx.fluid, ctx.neighbors, ctx.kernel, loss.loss())
            .map(|_| ());
        if result.is_ok() {
            if let Some(f) = self.loss_field {
                ctx.fluid.fields.vector_mut(f).copy_from_slice(loss.loss());
            }
            if let Some(f) = self.psi_field {
                ctx.fluid.fields.vector_mut(f).copy_from_slice(&self.psi);
            }
        }
        self.loss = loss;
        result?;
        ctx.fluid
            .velocities
            .par_iter_mut()
            .zip(self.correction.par_iter())
            .for_each(|(v, c)| *v += c);
        self.correction_s = started.elapsed().as_secs_f64();
        Ok(())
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
        assert!(serde_json::from_str::<VorticityRefinementParams>(r#"{"loss_against": "u_bar"}"#).is_err());
    }

    #[test]
    fn defaults_equal_the_old_ones_and_round_trip() {
        let p = VorticityRefinementParams::default();
        assert_eq!(p.gain, 1.0);
        assert_eq!(p.loss_against, LossVelocity::PredictedVelocity);
        let json = serde_json::to_value(&p).unwrap();
        assert_eq!(
            json,
            serde_json::json!({"gain": 1.0, "loss_against": "predicted_velocity"})
        );
        assert_eq!(serde_json::from_value::<VorticityRefinementParams>(json).unwrap(), p);
        let projected: VorticityRefinementParams =
            serde_json::from_str(r#"{"loss_against": "projected_velocity"}"#).unwrap();
        assert_eq!(projected.gain, 1.0);
        projected.validate("turbulence").unwrap();
    }
}
