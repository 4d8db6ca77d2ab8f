//! Vorticity confinement (Fedkiw, Stam and Jensen 2001; for SPH, Macklin and Mueller 2013;
//! `docs/methods.md` section 9):
//!
//! `omega_i = curl(v)_i` (renormalised, below), `eta_i = sum_j V_j (|omega_j| - |omega_i|) grad W_ij` (about
//! `grad |omega|`), `N_i = eta_i / |eta_i|` (0 where `eta_i = 0`), and
//! `a_i += epsilon N_i x omega_i`.
//!
//! `N` points toward the vortex core, so `N x omega` runs along the swirl and the force
//! accelerates it (SPlisHSPlasH's version has the opposite sign). The original plan
//! (`docs/methods.md` section 9) had `eta_i = sum_j V_j |omega_j| grad W_ij`; we use the
//! difference form, the same gradient in
//! the continuum, because the plain form adds `|omega_i| sum_j V_j grad W_ij`, which at a
//! free surface points into the fluid for any rotating flow and, being normalised, would
//! drive a spurious full-strength tangential force there.
//!
//! `omega` is the curl of the renormalised velocity gradient by default
//! ([`sph_core::operators::renormalised_curl`]): `N` follows every gradient of `|omega|`,
//! however small, at full strength, so a bias of the plain curl becomes a force. Next to a wall
//! the plain curl of a rigid rotation reads up to 10 % high in the first layer (measured in
//! the rigid-rotation case of `docs/methods.md` section 13 after 0.2 s), `N` points into the
//! wall there and the force brakes the rotation; the renormalised curl is exact for linear
//! fields. `renormalised_curl: false` gives the plain curl of Macklin and Mueller.

use crate::validation::non_negative;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sph_core::operators::{BoundaryField, curl, renormalised_curl};
use sph_core::{Real, SimError, StepContext, TurbulenceModel, Vec3};

/// The parameters of [`VorticityConfinementModel`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VorticityConfinementParams {
    /// The confinement strength `epsilon` (m/s in SI, since `a = epsilon N x omega`; >= 0).
    /// Default 0.01, a gentle strength at the scale of the paper's scenes (r = 0.01 m,
    /// speeds of a few m/s).
    pub epsilon: Real,
    /// Whether `omega` is the curl of the renormalised gradient (exact for every linear
    /// field, walls included; default) or the plain SPH curl (Macklin and Mueller 2013).
    pub renormalised_curl: bool,
}

impl Default for VorticityConfinementParams {
    fn default() -> Self {
        Self {
            epsilon: 0.01,
            renormalised_curl: true,
        }
    }
}

impl VorticityConfinementParams {
    /// Checks every value; errors name `{path}.{field}` and the allowed range.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        non_negative(path, "epsilon", self.epsilon)
    }
}

/// Vorticity confinement: a force that spins vortices up where numerical diffusion damps them.
#[derive(Debug, Default)]
pub struct VorticityConfinementModel {
    params: VorticityConfinementParams,
    omega: Vec<Vec3>,
    magnitude: Vec<Real>,
}

impl VorticityConfinementModel {
    /// The registry name.
    pub const NAME: &'static str = "confinement";

    /// The model; fails on parameters out of range.
    pub fn new(params: VorticityConfinementParams) -> Result<Self, SimError> {
        params.validate(Self::NAME)?;
        Ok(Self {
            params,
            ..Self::default()
        })
    }

    /// The parameters.
    pub fn params(&self) -> &VorticityConfinementParams {
        &self.params
    }
}

impl TurbulenceModel for VorticityConfinementModel {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    /// `a_i += epsilon N_i x omega_i`.
    fn add_accelerations(&mut self, ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        let fluid = &mut *ctx.fluid;
        let nb = ctx.neighbors;
        let n = fluid.len();
        self.omega.resize(n, Vec3::zeros());
        self.magnitude.resize(n, 0.0);
        let walls = BoundaryField::velocities(ctx.boundary);
        if self.params.renormalised_curl {
            let walls = Some((walls, &ctx.boundary.positions[..]));
            renormalised_curl(fluid, nb, &fluid.velocities, walls, &mut self.omega);
        } else {
            curl(fluid, nb, &fluid.velocities, Some(walls), &mut self.omega);
        }
        self.magnitude
            .par_iter_mut()
            .zip(self.omega.par_iter())
            .for_each(|(m, o)| *m = o.norm());
        let (omega, mag) = (&self.omega, &self.magnitude);
        // `V_j = m / rho_j`, cached with the densities.
        let vol = &fluid.volumes;
        let epsilon = self.params.epsilon;
        fluid.accelerations.par_iter_mut().enumerate().for_each(|(i, a)| {
            let mut eta = Vec3::zeros();
            for k in nb.fluid.range(i) {
                let j = nb.fluid.indices[k] as usize;
                eta += nb.fluid.gradients[k] * (vol[j] * (mag[j] - mag[i]));
            }
            let len = eta.norm();
            if len > 0.0 && len.is_finite() {
                *a += (eta / len).cross(&omega[i]) * epsilon;
            }
        });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_renormalised_curl_is_the_default_and_can_be_switched_off() {
        let p: VorticityConfinementParams = serde_json::from_str(r#"{"epsilon": 0.02}"#).unwrap();
        assert!(p.renormalised_curl);
        let p: VorticityConfinementParams = serde_json::from_str(r#"{"renormalised_curl": false}"#).unwrap();
        assert!(!p.renormalised_curl);
        assert_eq!(p.epsilon, 0.01);
        assert!(serde_json::from_str::<VorticityConfinementParams>(r#"{"renormalized_curl": false}"#).is_err());
    }

    #[test]
    fn negative_epsilon_is_refused() {
        let err = VorticityConfinementModel::new(VorticityConfinementParams {
            epsilon: -1.0,
            ..Default::default()
        })
        .unwrap_err()
        .to_string();
        assert!(err.contains("confinement.epsilon"), "{err}");
    }
}
