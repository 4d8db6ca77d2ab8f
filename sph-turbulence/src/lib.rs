//! # sph-turbulence
//!
//! Turbulence models behind sph-core's [`TurbulenceModel`](sph_core::TurbulenceModel) trait:
//!
//! | name | type | method |
//! |---|---|---|
//! | `mcvsph` | [`McvsphModel`] | Monte Carlo Vortical SPH, Ye et al. (CGF 2024), Alg. 2 |
//! | `full_biot_savart` | [`FullBiotSavartModel`] | the same correction with every particle a vortex particle |
//! | `micropolar` | [`MicropolarModel`] | micropolar SPH, Bender et al. (2019) |
//! | `vrsph` | [`VorticityRefinementModel`] | vorticity refinement, Liu et al. (2021) |
//! | `confinement` | [`VorticityConfinementModel`] | vorticity confinement, Fedkiw et al. (2001) |
//!
//! The pieces MCVSPH is built from are public, so that they can be tested and replaced:
//! the vorticity loss of Alg. 1 ([`VorticityLoss`], shared with VRSPH), the pre-sampled
//! subset ([`VortexSampleSet`]), and the Monte Carlo Biot-Savart velocity
//! ([`MonteCarloBiotSavart`]) whose summation is a trait ([`BiotSavartSummation`]: the
//! direct sum [`DirectSummation`], the target-clustered local expansions
//! [`LocalExpansionSummation`], the Barnes-Hut tree code [`BarnesHutSummation`], and
//! [`AutoSummation`], which picks one by the vortex count; the block `summation`,
//! [`SummationParams`]).
//!
//! The parameters the vortex-correction models share have one definition and one
//! validation: the block `correction` ([`VortexCorrectionParams`]: `c`, core radius, stage,
//! sign, limiter) of MCVSPH and the full sum, and the key `loss` ([`LossReading`], read by
//! one [`LossTracker`]) of MCVSPH, the full sum and VRSPH; MCVSPH adds the block `sampling`
//! ([`VortexSamplingParams`]) and the key `loss_region` ([`LossMeasurement`], with
//! [`LossRegion`]). Blocks are nested in the JSON and refuse unknown keys.
//!
//! Per-particle state and outputs are registered as fields on the fluid, so that they follow
//! reordering and removal and exporters write them by name: `vorticity_loss` (MCVSPH, the
//! full sum, VRSPH), `carried_vorticity` and `carried_vorticity_valid` (the Lagrangian
//! reading of the loss), `vortex_sample` (MCVSPH), `micro_rotation` (micropolar) and
//! `stream_function` (VRSPH).
//!
//! Every model depends on sph-core only: none knows the pressure solver it runs with.

pub mod biot_savart;
pub mod clustering;
pub mod confinement;
pub mod correction;
pub mod correction_params;
#[cfg(all(target_arch = "x86_64", not(feature = "f64")))]
mod direct_avx512;
pub mod full_biot_savart;
pub mod local_expansion;
mod local_polynomial;
pub mod loss_reading;
pub mod mcvsph;
pub mod micropolar;
pub mod sampling;
pub mod summation_params;
pub mod tree_summation;
mod validation;
mod vortex_method;
pub mod vorticity_loss;
pub mod vrsph;

pub use biot_savart::{
    BiotSavartSummation, DirectBuild, DirectSummation, LANES, MonteCarloBiotSavart, VortexParticles, VortexVolume,
};
pub use confinement::{VorticityConfinementModel, VorticityConfinementParams};
pub use correction_params::{CorrectionSign, LossReading, VortexCorrectionParams};
pub use full_biot_savart::{FullBiotSavartModel, FullBiotSavartParams};
pub use local_expansion::LocalExpansionSummation;
pub use loss_reading::{CARRIED_VORTICITY_FIELD, CARRIED_VORTICITY_VALID_FIELD, LossTracker};
pub use mcvsph::{LossMeasurement, McvsphModel, McvsphParams};
pub use micropolar::{MICRO_ROTATION_FIELD, MicropolarCoefficients, MicropolarModel, MicropolarParams};
pub use sampling::{SampleStrength, VORTEX_SAMPLE_FIELD, VortexSampleSet, VortexSamplingParams};
pub use summation_params::{AutoSummation, SummationMethod, SummationParams};
pub use tree_summation::BarnesHutSummation;
pub use vorticity_loss::{LossRegion, VORTICITY_LOSS_FIELD, VorticityLoss};
pub use vrsph::{STREAM_FUNCTION_FIELD, VorticityRefinementModel, VorticityRefinementParams};

/// sph-core's stage of a velocity correction, the `stage` of [`VortexCorrectionParams`].
pub use sph_core::CorrectionStage;
