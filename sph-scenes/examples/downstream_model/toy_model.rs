//! A toy turbulence model written outside the workspace's crates: linear drag toward rest,
//! `a_i -= k v_i`. It only implements `sph_core::TurbulenceModel`; nothing in the workspace
//! knows about it.

use serde::{Deserialize, Serialize};
use sph_core::{InitContext, Real, SimError, StepContext, TurbulenceModel};

/// Parameters of [`LinearDrag`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinearDragParams {
    /// Drag rate k (1/s).
    pub rate_per_s: Real,
}

impl Default for LinearDragParams {
    fn default() -> Self {
        Self { rate_per_s: 2.0 }
    }
}

/// `a_i -= k v_i`, exported as the per-particle field `drag_work` (the power per unit mass
/// the drag removes, W/kg).
#[derive(Debug)]
pub struct LinearDrag {
    params: LinearDragParams,
    field: Option<sph_core::FieldId>,
}

impl LinearDrag {
    /// Validates the parameters (`path` is the key path of the model in the scene).
    pub fn new(params: LinearDragParams, path: &str) -> Result<Self, SimError> {
        if !(params.rate_per_s >= 0.0 && params.rate_per_s.is_finite()) {
            return Err(SimError::invalid(
                format!("{path}.rate_per_s"),
                params.rate_per_s,
                "a non-negative rate in 1/s",
            ));
        }
        Ok(Self { params, field: None })
    }
}

impl TurbulenceModel for LinearDrag {
    fn name(&self) -> &'static str {
        "linear_drag"
    }

    fn init(&mut self, ctx: &mut InitContext<'_>) -> Result<(), SimError> {
        self.field = Some(ctx.fluid.register_scalar_field("drag_work")?);
        Ok(())
    }

    fn add_accelerations(&mut self, ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        let k = self.params.rate_per_s;
        let fluid = &mut *ctx.fluid;
        let field = self
            .field
            .ok_or_else(|| SimError::invalid("turbulence", "linear_drag", "init before the first step"))?;
        let work = fluid.fields.scalar_mut(field);
        for ((a, v), w) in fluid
            .accelerations
            .iter_mut()
            .zip(&fluid.velocities)
            .zip(work.iter_mut())
        {
            *a -= v * k;
            *w = k * v.norm_squared();
        }
        Ok(())
    }
}
