//! The full Biot-Savart baseline of Ye et al. (CGF 2024): the correction of MCVSPH with
//! every fluid particle a vortex particle (`N = N_f`) of volume `c V_k` (`V_k = m / rho_k`),
//! summed exactly, `O(N_f^2)`: the paper reports it at about 63 times DFSPH's cost
//! (`docs/methods.md` section 10, "decisions"). It shares the vorticity loss of Alg. 1, the
//! smoothing of Eq. (28), the vortex particles, the summation and the parameter block
//! `correction` with [`crate::McvsphModel`].
//!
//! `u_corr_i = c (1 / 4 pi) sum_{k != i} V_k omega_hat_k x (x_i - x_k) / (|x_i - x_k|^2 + eps^2)^(3/2)`
//! (Eqs. (24), (26) with the Rosenhead-Moore core `eps`), added by Eq. (29).
//!
//! ```json
//! {"type": "full_biot_savart",
//!  "correction": {"volume_coefficient": 0.05, "core_radius_m": null, "stage": "after_projection",
//!                 "sign": "physical", "limiter": false},
//!  "loss": "within_step",
//!  "summation": {"method": "auto", "opening_angle": 0.7, "leaf_size": 32, "local_opening_angle": 0.6,
//!                "box_size": 128, "two_level_from_targets": 120000, "local_from_vortices": 200,
//!                "tree_from_vortices": 16000}}
//! ```

use crate::biot_savart::{BiotSavartSummation, DirectSummation, VortexVolume};
use crate::correction_params::{LossReading, VortexCorrectionParams, validate_correction};
use crate::summation_params::SummationParams;
use crate::vortex_method::VortexCorrector;
use serde::{Deserialize, Serialize};
use sph_core::{
    CorrectionStage, CubicSpline, Fluid, InitContext, Neighborhood, SimError, StepContext, TurbulenceModel, Vec3,
};

/// The parameters of [`FullBiotSavartModel`]: those of [`crate::McvsphParams`] without the
/// sampling, with the same defaults, so that the two models differ only by the sampling.
/// Unknown keys, also inside the block, are errors.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FullBiotSavartParams {
    /// The JSON block `correction`: `c` (here scaling each particle's volume, `c V_k`), the
    /// core radius, stage, sign and limiter. Default as for MCVSPH: `c = 0.05`, core radius
    /// the particle diameter (the radius of a volume `c V_k` is below it), after the
    /// projection, the physical sign, no limiter.
    pub correction: VortexCorrectionParams,
    /// How the vorticity loss of Alg. 1 is read (JSON key `loss`). Default
    /// [`WithinStep`](LossReading::WithinStep), as for MCVSPH.
    pub loss: LossReading,
    /// The JSON block `summation`: how Eq. (26) is summed. Default `auto`: the exact sum
    /// below 200 fluid particles, the target-clustered local expansions (within about 0.5 %
    /// of it) below 16 000, the Barnes-Hut tree code (within about 1 %) from there on
    /// ([`SummationParams`]); `{"method": "direct"}` is the paper's exact baseline.
    pub summation: SummationParams,
}

impl FullBiotSavartParams {
    /// Checks every value; errors name the full key path below `path`
    /// (`{path}.correction.volume_coefficient`, `{path}.loss`, ...) and the allowed
    /// range.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        self.summation.validate(&format!("{path}.{}", SummationParams::KEY))?;
        validate_correction(&self.correction, self.loss, path)
    }
}

/// Every fluid particle a vortex particle: the costly baseline MCVSPH estimates.
#[derive(Debug)]
pub struct FullBiotSavartModel {
    params: FullBiotSavartParams,
    all: Vec<u32>,
    corrector: VortexCorrector,
}

impl Default for FullBiotSavartModel {
    fn default() -> Self {
        Self {
            params: FullBiotSavartParams::default(),
            all: Vec::new(),
            corrector: VortexCorrector::new(Box::new(DirectSummation::new()), LossReading::default()),
        }
    }
}

impl FullBiotSavartModel {
    /// The registry name.
    pub const NAME: &'static str = "full_biot_savart";

    /// The model with the summation of its `summation` block; fails on parameters out of
    /// range.
    pub fn new(params: FullBiotSavartParams) -> Result<Self, SimError> {
        let summation = params
            .summation
            .build(&format!("{}.{}", Self::NAME, SummationParams::KEY))?;
        Self::with_summation(params, summation)
    }

    /// The model with another Biot-Savart summation (one of a downstream crate, say); the
    /// `summation` block is then not used.
    pub fn with_summation(
        params: FullBiotSavartParams,
        summation: Box<dyn BiotSavartSummation>,
    ) -> Result<Self, SimError> {
        params.validate(Self::NAME)?;
        let reading = params.loss;
        Ok(Self {
            params,
            all: Vec::new(),
            corrector: VortexCorrector::new(summation, reading),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &FullBiotSavartParams {
        &self.params
    }

    /// The summation's name.
    pub fn summation_name(&self) -> &'static str {
        self.corrector.summation_name()
    }

    /// The last correction added to the velocities (m/s).
    pub fn last_correction(&self) -> &[Vec3] {
        self.corrector.correction()
    }

    /// The correction for an explicit vorticity loss (1/s, one per fluid particle), as
    /// [`correct_velocities`](TurbulenceModel::correct_velocities) would add it (signed,
    /// before the limiter).
    pub fn correction_for_loss(
        &mut self,
        fluid: &Fluid,
        neighbors: &Neighborhood,
        kernel: &CubicSpline,
        loss: &[Vec3],
    ) -> Result<&[Vec3], SimError> {
        fill_all(&mut self.all, fluid.len());
        let c = &self.params.correction;
        let volume = VortexVolume::ParticleVolume(c.volume_coefficient);
        let eps = c.core_radius(fluid.particle_spacing(), volume.typical_m3(fluid.rest_volume()));
        let sign = c.sign.factor();
        self.corrector
            .correction_for_loss(fluid, neighbors, kernel, loss, &self.all, volume, eps, sign)
    }
}

/// `all = 0..n`.
fn fill_all(all: &mut Vec<u32>, n: usize) {
    if all.len() != n {
        all.clear();
        all.extend(0..n as u32);
    }
}

impl TurbulenceModel for FullBiotSavartModel {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    /// Registers the exported `vorticity_loss` field.
    fn init(&mut self, ctx: &mut InitContext<'_>) -> Result<(), SimError> {
        self.corrector.register_fields(ctx.fluid)?;
        Ok(())
    }

    /// The vorticity loss of Alg. 1.
    fn observe(&mut self, ctx: &StepContext<'_>) -> Result<(), SimError> {
        self.corrector.observe(ctx, None);
        Ok(())
    }

    /// [`VortexCorrectionParams::stage`].
    fn correction_stage(&self) -> CorrectionStage {
        self.params.correction.stage
    }

    /// Eq. (29), `u_i += u_corr_i`, with every particle a vortex particle; the loss read as
    /// [`FullBiotSavartParams::loss`] says.
    fn correct_velocities(&mut self, ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        fill_all(&mut self.all, ctx.fluid.len());
        let p = &self.params;
        let volume = VortexVolume::ParticleVolume(p.correction.volume_coefficient);
        self.corrector
            .correct_step(ctx, Self::NAME, &self.all, volume, &p.correction)
    }

    /// `vorticity_loss_s`, `smoothing_s`, `biot_savart_s` (seconds, last step),
    /// `limited_corrections` and `biot_savart_interactions` (`N_f^2`).
    fn counters(&self) -> Vec<(&'static str, f64)> {
        let c = self.corrector.counters;
        vec![
            ("vorticity_loss_s", c.loss_s),
            ("smoothing_s", c.smoothing_s),
            ("biot_savart_s", c.biot_savart_s),
            ("limited_corrections", c.limited as f64),
            ("biot_savart_interactions", c.interactions),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correction_params::CorrectionSign;
    use sph_core::Real;

    #[test]
    fn defaults_equal_the_old_flat_defaults_and_round_trip() {
        let p = FullBiotSavartParams::default();
        assert_eq!(p.correction.volume_coefficient, 0.05);
        assert_eq!(p.correction.core_radius_m, None);
        assert_eq!(p.correction.stage, CorrectionStage::AfterProjection);
        assert!(!p.correction.limiter);
        assert_eq!(p.correction.sign, CorrectionSign::Physical);
        assert_eq!(p.loss, LossReading::WithinStep);
        assert_eq!(p.correction, crate::McvsphParams::default().correction);
        let json = serde_json::to_value(&p).unwrap();
        assert_eq!(
            json,
            serde_json::json!({
                "correction": {
                    "volume_coefficient": 0.05 as Real,
                    "core_radius_m": null,
                    "stage": "after_projection",
                    "sign": "physical",
                    "limiter": false
                },
                "loss": "within_step",
                "summation": {
                    "method": "auto",
                    "opening_angle": 0.7 as Real,
                    "leaf_size": 32,
                    "local_opening_angle": 0.6 as Real,
                    "box_size": 128,
                    "two_level_from_targets": 120000,
                    "local_from_vortices": 200,
                    "tree_from_vortices": 16000
                }
            })
        );
        assert_eq!(serde_json::from_value::<FullBiotSavartParams>(json).unwrap(), p);
    }

    #[test]
    fn validation_names_the_full_path_and_unknown_keys_are_refused() {
        FullBiotSavartParams::default().validate("t").unwrap();
        let err = FullBiotSavartModel::new(FullBiotSavartParams {
            correction: VortexCorrectionParams {
                volume_coefficient: 2.0,
                ..Default::default()
            },
            ..Default::default()
        })
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("`full_biot_savart.correction.volume_coefficient` = 2"),
            "{err}"
        );
        assert!(err.contains("a fraction in (0, 1]"), "{err}");
        assert!(serde_json::from_str::<FullBiotSavartParams>(r#"{"samples": 3}"#).is_err());
        assert!(serde_json::from_str::<FullBiotSavartParams>(r#"{"sampling": {}}"#).is_err());
        let err = serde_json::from_str::<FullBiotSavartParams>(r#"{"correction": {"core_radius": 0.01}}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown field `core_radius`"), "{err}");
    }
}
