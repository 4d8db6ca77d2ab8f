//! MCVSPH, Monte Carlo Vortical SPH (Ye et al., Computer Graphics Forum 2024), Alg. 2:
//! the vorticity that the pressure projection destroys is measured as the vorticity loss
//! (Alg. 1, Eqs. (18) to (22)), carried by vortex particles on a fixed random subset of the
//! fluid particles (pre-sampling, Eq. (24)), smoothed (Eq. (28)), and its Biot-Savart
//! velocity, estimated by Monte Carlo (Eqs. (26), (27)), is added back (Eq. (29)):
//!
//! `u_corr_i = (c V0 N_f / N) (1 / 4 pi) sum_{k in samples, k != i} omega_hat_k x (x_i - x_k) / (|x_i - x_k|^2 + eps^2)^(3/2)`
//!
//! With `c = 1` this is the unbiased uniform-sampling estimator of the full Biot-Savart sum
//! over the fluid (with every particle's volume taken as the rest volume `V0`); `c` scales
//! it (`docs/methods.md` section 10).
//!
//! The parameters are three blocks, the last two shared with [`crate::FullBiotSavartModel`]
//! (and `loss` with [`crate::VorticityRefinementModel`]):
//!
//! ```json
//! {"type": "mcvsph",
//!  "sampling": {"fraction": 0.01, "samples": null, "seed": null},
//!  "correction": {"volume_coefficient": 0.05, "core_radius_m": null, "stage": "after_projection",
//!                 "sign": "physical", "limiter": false},
//!  "loss": "within_step", "loss_region": "near_samples",
//!  "summation": {"method": "auto", "opening_angle": 0.7, "leaf_size": 32, "local_opening_angle": 0.6,
//!                "box_size": 128, "two_level_from_targets": 120000, "local_from_vortices": 200,
//!                "tree_from_vortices": 16000}}
//! ```

use crate::biot_savart::{BiotSavartSummation, DirectSummation, VortexVolume};
use crate::correction_params::{LossReading, VortexCorrectionParams, validate_correction};
use crate::sampling::{SampleStrength, VortexSampleSet, VortexSamplingParams};
use crate::summation_params::SummationParams;
use crate::vortex_method::VortexCorrector;
use serde::{Deserialize, Serialize};
use sph_core::{
    CorrectionStage, CubicSpline, Fluid, InitContext, Neighborhood, Real, SimError, StateReader, StateWriter,
    StepContext, TurbulenceModel, Vec3,
};

/// The parameters of [`McvsphModel`]: the pre-sampling (Alg. 2, line 1), the correction of
/// Eqs. (24) to (29) and how the loss of Alg. 1 is read. Every key is
/// optional (the defaults below); unknown keys, also inside the blocks, are errors.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct McvsphParams {
    /// The JSON block `sampling`: the sample fraction or count `N` and the seed of the
    /// pre-sampling. Default 1 % of the fluid particles, the scene's seed.
    pub sampling: VortexSamplingParams,
    /// The JSON block `correction`: `c`, the core radius, stage, sign and limiter of the
    /// correction. Default `c = 0.05`, core radius that of the vortex particle's volume (at
    /// least the particle diameter), after the projection, the physical sign, no limiter.
    pub correction: VortexCorrectionParams,
    /// How the vorticity loss is read (JSON key `loss`). Default
    /// [`WithinStep`](LossReading::WithinStep), `omega_next - curl(u_bar)`, as Alg. 1 reads.
    pub loss: LossReading,
    /// Where the loss is measured (JSON key `loss_region`). Default
    /// [`NearSamples`](LossMeasurement::NearSamples): only where the smoothing of Eq. (28)
    /// reads it.
    pub loss_region: LossMeasurement,
    /// The JSON block `summation`: how Eq. (26) is summed. Default `auto`: the direct sum
    /// below 200 vortex particles, the target-clustered local expansions below 16 000 (1 %
    /// of 1.6 M fluid particles), the Barnes-Hut tree code from there on ([`SummationParams`]).
    pub summation: SummationParams,
}

impl McvsphParams {
    /// Checks every value; errors name the full key path below `path`
    /// (`{path}.sampling.fraction`, `{path}.correction.volume_coefficient`,
    /// `{path}.loss`, ...) and the allowed range.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        self.sampling
            .validate(&format!("{path}.{}", VortexSamplingParams::KEY))?;
        self.summation.validate(&format!("{path}.{}", SummationParams::KEY))?;
        validate_correction(&self.correction, self.loss, path)
    }
}

/// Where MCVSPH measures the vorticity loss of Alg. 1 (the JSON key `loss_region`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LossMeasurement {
    /// At the samples and their fluid neighbours, the support of the smoothing of Eq. (28),
    /// which is all the correction reads: the same correction as
    /// [`Everywhere`](Self::Everywhere), bit for bit, at about a quarter of the particles at
    /// 1 % of samples. The exported `vorticity_loss` is zero elsewhere. A sample drawn during a
    /// step (replacing one that left the fluid, or added as the fluid grows) carries on that
    /// step only the loss of those of its neighbours that lie near other samples (usually
    /// none). With cluster strengths, which read the loss everywhere, or the
    /// Lagrangian reading, which carries a prediction on every particle, the loss is measured
    /// everywhere regardless.
    #[default]
    NearSamples,
    /// At every fluid particle (for a complete exported `vorticity_loss` field).
    Everywhere,
}

/// MCVSPH (Ye et al. 2024, Alg. 2) with an interchangeable Biot-Savart summation.
#[derive(Debug)]
pub struct McvsphModel {
    params: McvsphParams,
    samples: Option<VortexSampleSet>,
    corrector: VortexCorrector,
}

impl Default for McvsphModel {
    fn default() -> Self {
        Self {
            params: McvsphParams::default(),
            samples: None,
            corrector: VortexCorrector::new(Box::new(DirectSummation::new()), LossReading::default()),
        }
    }
}

impl McvsphModel {
    /// The registry name.
    pub const NAME: &'static str = "mcvsph";

    /// The model with the summation of its `summation` block; fails on parameters out of
    /// range.
    pub fn new(params: McvsphParams) -> Result<Self, SimError> {
        let summation = params
            .summation
            .build(&format!("{}.{}", Self::NAME, SummationParams::KEY))?;
        Self::with_summation(params, summation)
    }

    /// The model with another Biot-Savart summation (one of a downstream crate, say); the
    /// `summation` block is then not used.
    pub fn with_summation(params: McvsphParams, summation: Box<dyn BiotSavartSummation>) -> Result<Self, SimError> {
        params.validate(Self::NAME)?;
        let reading = params.loss;
        Ok(Self {
            params,
            samples: None,
            corrector: VortexCorrector::new(summation, reading),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &McvsphParams {
        &self.params
    }

    /// The samples' particle indices as of the last correction (or the draw).
    pub fn sample_indices(&self) -> &[u32] {
        self.samples.as_ref().map_or(&[], |s| s.indices())
    }

    /// The last correction added to the velocities, one per fluid particle (m/s).
    pub fn last_correction(&self) -> &[Vec3] {
        self.corrector.correction()
    }

    /// The correction of Eq. (27) for an explicit vorticity loss (1/s, one value per fluid
    /// particle), as [`correct_velocities`](TurbulenceModel::correct_velocities) would add
    /// it (signed, before the limiter). `fluid` is mutable because the samples are brought up
    /// to date with its order first; [`init`](TurbulenceModel::init) must have run.
    pub fn correction_for_loss(
        &mut self,
        fluid: &mut Fluid,
        neighbors: &Neighborhood,
        kernel: &CubicSpline,
        loss: &[Vec3],
    ) -> Result<&[Vec3], SimError> {
        let (samples, volume) = sync_samples(&mut self.samples, &self.params, fluid)?;
        let eps = self
            .params
            .correction
            .core_radius(fluid.particle_spacing(), volume.typical_m3(fluid.rest_volume()));
        let sign = self.params.correction.sign.factor();
        self.corrector
            .correction_for_loss(fluid, neighbors, kernel, loss, samples, volume, eps, sign)
    }
}

/// Brings the samples up to date and returns them with the Monte Carlo volume
/// `c V0 N_f / N` of Eq. (27).
fn sync_samples<'s>(
    set: &'s mut Option<VortexSampleSet>,
    params: &McvsphParams,
    fluid: &mut Fluid,
) -> Result<(&'s [u32], VortexVolume), SimError> {
    let Some(set) = set.as_mut() else {
        return Err(SimError::invalid(
            McvsphModel::NAME,
            "not initialised",
            "init must run before the first step",
        ));
    };
    // The count follows the fluid (fraction x N_f, or the fixed `samples`), so that a fluid
    // grown by emitters keeps its sampling density.
    set.set_target(params.sampling.sample_count(fluid.len()));
    let samples = set.sync(fluid)?;
    let cell = if samples.is_empty() {
        0.0
    } else {
        fluid.rest_volume() * (fluid.len() as Real / samples.len() as Real)
    };
    let c = params.correction.volume_coefficient;
    let volume = match params.sampling.strength {
        SampleStrength::Smoothed => VortexVolume::Uniform(c * cell),
        SampleStrength::Cluster => VortexVolume::Cluster {
            coefficient: c,
            mean_volume_m3: cell,
        },
    };
    Ok((samples, volume))
}

impl TurbulenceModel for McvsphModel {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    /// Registers `vorticity_loss` and `vortex_sample` and draws the samples (Alg. 2, line 1).
    fn init(&mut self, ctx: &mut InitContext<'_>) -> Result<(), SimError> {
        let seed = self.params.sampling.seed.unwrap_or(ctx.seed);
        let mut set = VortexSampleSet::new(seed);
        set.draw(ctx.fluid, self.params.sampling.sample_count(ctx.fluid.len()))?;
        self.samples = Some(set);
        self.corrector.register_fields(ctx.fluid)?;
        Ok(())
    }

    /// The sample set's generator, target and counter (its membership is the
    /// `vortex_sample` field, which the fluid carries).
    fn save_state(&self, out: &mut StateWriter) -> Result<(), SimError> {
        out.bool(self.samples.is_some());
        match &self.samples {
            Some(set) => set.save_state(out),
            None => Ok(()),
        }
    }

    fn restore_state(&mut self, state: &mut StateReader<'_>) -> Result<(), SimError> {
        match (state.bool()?, &mut self.samples) {
            (true, Some(set)) => set.restore_state(state),
            (false, None) => Ok(()),
            _ => Err(SimError::Checkpoint {
                section: Self::NAME,
                reason: "the sample set was saved before or after the model's init".into(),
            }),
        }
    }

    /// The vorticity loss of Alg. 1 from `u(n)`, `a` and `dt`.
    fn observe(&mut self, ctx: &StepContext<'_>) -> Result<(), SimError> {
        let near_samples = self.params.loss_region == LossMeasurement::NearSamples
            && self.params.sampling.strength == SampleStrength::Smoothed;
        let flags = match self.samples.as_ref().and_then(|s| s.field()) {
            Some(field) if near_samples => Some(ctx.fluid.fields.scalar(field)),
            _ => None,
        };
        self.corrector.observe(ctx, flags);
        Ok(())
    }

    /// [`VortexCorrectionParams::stage`].
    fn correction_stage(&self) -> CorrectionStage {
        self.params.correction.stage
    }

    /// Eq. (29): `u_i += u_corr_i` (Eqs. (26) to (28)) from the loss as
    /// [`McvsphParams::loss`] reads it.
    fn correct_velocities(&mut self, ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        let (samples, volume) = sync_samples(&mut self.samples, &self.params, ctx.fluid)?;
        let p = &self.params;
        self.corrector
            .correct_step(ctx, Self::NAME, samples, volume, &p.correction)
    }

    /// `vorticity_loss_s`, `smoothing_s`, `biot_savart_s` (seconds of the last step's
    /// phases), `limited_corrections`, `vortex_samples`, `replaced_samples` (last step) and
    /// `biot_savart_interactions` (`N_f x N`).
    fn counters(&self) -> Vec<(&'static str, f64)> {
        let c = self.corrector.counters;
        let (n, replaced) = self
            .samples
            .as_ref()
            .map_or((0, 0), |s| (s.indices().len(), s.replaced_last()));
        vec![
            ("vorticity_loss_s", c.loss_s),
            ("smoothing_s", c.smoothing_s),
            ("biot_savart_s", c.biot_savart_s),
            ("limited_corrections", c.limited as f64),
            ("vortex_samples", n as f64),
            ("replaced_samples", replaced as f64),
            ("biot_savart_interactions", c.interactions),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correction_params::CorrectionSign;

    #[test]
    fn defaults_equal_the_old_flat_defaults() {
        // The defaults of the flat parameters these blocks replace: sample_fraction 0.01,
        // samples and seed unset, volume_coefficient 0.05, core_radius_m unset (the radius of
        // the vortex volume, at least the diameter), applied after the projection, no limiter,
        // the physical sign, the loss within the step.
        let p = McvsphParams::default();
        assert_eq!(p.sampling.fraction, 0.01);
        assert_eq!(p.sampling.samples, None);
        assert_eq!(p.sampling.seed, None);
        assert_eq!(p.correction.volume_coefficient, 0.05);
        assert_eq!(p.correction.core_radius_m, None);
        assert_eq!(p.correction.stage, CorrectionStage::AfterProjection);
        assert!(!p.correction.limiter);
        assert_eq!(p.correction.sign, CorrectionSign::Physical);
        assert_eq!(p.loss, LossReading::WithinStep);
        p.validate("turbulence").unwrap();
    }

    #[test]
    fn the_defaults_round_trip_through_json_in_their_nested_shape() {
        let json = serde_json::to_value(McvsphParams::default()).unwrap();
        assert_eq!(
            json,
            serde_json::json!({
                "sampling": {"fraction": 0.01 as Real, "samples": null, "seed": null, "strength": "smoothed"},
                "correction": {
                    "volume_coefficient": 0.05 as Real,
                    "core_radius_m": null,
                    "stage": "after_projection",
                    "sign": "physical",
                    "limiter": false
                },
                "loss": "within_step",
                "loss_region": "near_samples",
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
        assert_eq!(
            serde_json::from_value::<McvsphParams>(json).unwrap(),
            McvsphParams::default()
        );
        assert_eq!(
            serde_json::from_str::<McvsphParams>("{}").unwrap(),
            McvsphParams::default()
        );
        let p = McvsphParams {
            sampling: VortexSamplingParams {
                samples: Some(100),
                seed: Some(7),
                strength: SampleStrength::Cluster,
                ..Default::default()
            },
            correction: VortexCorrectionParams {
                stage: CorrectionStage::BeforeProjection,
                sign: CorrectionSign::AuthorsCode,
                ..Default::default()
            },
            ..Default::default()
        };
        let text = serde_json::to_string(&p).unwrap();
        assert_eq!(serde_json::from_str::<McvsphParams>(&text).unwrap(), p);
        let partial: McvsphParams = serde_json::from_str(r#"{"correction": {"volume_coefficient": 0.06}}"#).unwrap();
        assert_eq!(partial.sampling.fraction, 0.01);
        assert_eq!(partial.correction.volume_coefficient, 0.06);
        assert_eq!(partial.correction.stage, CorrectionStage::AfterProjection);
    }

    #[test]
    fn unknown_keys_are_refused_by_name_also_inside_the_blocks() {
        for (json, key) in [
            (r#"{"correction": {"volume_coeficient": 0.06}}"#, "volume_coeficient"),
            (r#"{"sampling": {"percent": 1}}"#, "percent"),
            (r#"{"sample_fraction": 0.01}"#, "sample_fraction"),
            (r#"{"volume_coefficient": 0.05}"#, "volume_coefficient"),
        ] {
            let err = serde_json::from_str::<McvsphParams>(json).unwrap_err().to_string();
            assert!(err.contains(&format!("unknown field `{key}`")), "{json}: {err}");
        }
        // A strength that does not exist is refused with the ones that do.
        let err = serde_json::from_str::<McvsphParams>(r#"{"sampling": {"strength": "voronoi"}}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown variant `voronoi`"), "{err}");
        assert!(err.contains("`smoothed`") && err.contains("`cluster`"), "{err}");
    }

    #[test]
    fn out_of_range_values_are_refused_with_their_full_path() {
        let bad = McvsphParams {
            correction: VortexCorrectionParams {
                volume_coefficient: 1.5,
                ..Default::default()
            },
            ..Default::default()
        };
        let err = bad.validate("turbulence").unwrap_err().to_string();
        assert!(
            err.contains("`turbulence.correction.volume_coefficient` = 1.5"),
            "{err}"
        );
        assert!(err.contains("a fraction in (0, 1]"), "{err}");
        let err = McvsphModel::new(bad).unwrap_err().to_string();
        assert!(err.contains("`mcvsph.correction.volume_coefficient`"), "{err}");
        let bad = McvsphParams {
            sampling: VortexSamplingParams {
                fraction: 0.0,
                ..Default::default()
            },
            ..Default::default()
        };
        let err = bad.validate("turbulence").unwrap_err().to_string();
        assert!(err.contains("`turbulence.sampling.fraction`"), "{err}");
        for bad in [
            McvsphParams {
                correction: VortexCorrectionParams {
                    core_radius_m: Some(-0.01),
                    ..Default::default()
                },
                ..Default::default()
            },
            McvsphParams {
                sampling: VortexSamplingParams {
                    samples: Some(0),
                    ..Default::default()
                },
                ..Default::default()
            },
            McvsphParams {
                correction: VortexCorrectionParams {
                    stage: CorrectionStage::BeforeProjection,
                    ..Default::default()
                },
                loss: LossReading::Projected,
                ..Default::default()
            },
        ] {
            assert!(McvsphModel::new(bad).is_err());
        }
    }
}
