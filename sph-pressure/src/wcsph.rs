//! WCSPH, weakly compressible SPH (Becker and Teschner 2007), as in docs/methods.md section 4.
//!
//! - State equation (Tait): `p_i = k ((rho_i / rho0)^gamma - 1)` with `rho_i` clamped to at
//!   least `rho0` first, so that there is no negative pressure (no tension at the free
//!   surface);
//! - symmetric pressure acceleration with one-sided Akinci boundaries:
//!   `a_i = -sum_j m (p_i / rho_i^2 + p_j / rho_j^2) ∇W_ij - sum_b rho0 V_b (p_i / rho_i^2) ∇W_ib`.
//!   This is the variational form (the derivative of the internal energy through the
//!   boundary's share of `rho_i`), so the walls are conservative: kinetic plus potential
//!   energy never exceeds its initial value. The mirrored form of docs/methods.md section 4
//!   (`p_b = p_i`, `rho_b = rho0`, adding `p_i / rho0^2`) is kept behind
//!   `mirror_boundary_pressure`: it pushes twice as hard but is not the gradient of an
//!   energy, and on the `dam-break` scene it raised the total energy by 1.4 % of the initial
//!   potential energy within 200 steps;
//! - the acoustic limit `dt <= 0.4 h / c_s` with `c_s = sqrt(k gamma / rho0)`, through
//!   [`PressureSolver::max_time_step_s`].
//!
//! `project` applies the pressure acceleration computed from the current densities (positions
//! `x(n)`) to the predicted velocities: `v += dt a_p` (symplectic Euler). The pressure is the
//! physical one (Pa) and goes to the `pressure` field as it is. A fluid column of height `H`
//! compresses by about `g H / c_s^2` at its bottom.

use crate::iteration::mean_positive;
use crate::{PRESSURE_FIELD, validate};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sph_core::{FieldId, Fluid, InitContext, PressureSolver, Real, SimError, SolveReport, StepContext, Vec3};

/// WCSPH's parameters (the scene file's `{"type": "wcsph", ...}` block).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WcsphParams {
    /// The least stiffness k of the Tait equation (Pa). Default 50 000 Pa (docs/methods.md
    /// section 4): sound speed `sqrt(k gamma / rho0)` = 18.7 m/s, about `10 sqrt(2 g H)` for
    /// H = 0.2 m. Faster scenes raise it through `max_mach_number`.
    pub stiffness_pa: Real,
    /// The largest Mach number `v_ref / c_s` allowed (in (0, 1]), `v_ref` the scene's speed
    /// scale (the fall speed `sqrt(2 g H)`, the fastest initial particle, emitter or
    /// boundary point; [`InitContext::reference_speed_m_s`]): `init` raises the stiffness to
    /// `rho0 (v_ref / M)^2 / gamma` where `stiffness_pa` gives a slower sound. Default 0.1,
    /// Monaghan's (1994) `c_s >= 10 v_max`, which keeps the density error near `M^2` = 1 %.
    /// `null` uses `stiffness_pa` as given.
    pub max_mach_number: Option<Real>,
    /// The exponent gamma of the Tait equation (dimensionless). Default 7, Becker and
    /// Teschner's (and Monaghan's) value for water.
    pub exponent: Real,
    /// The acoustic time-step limit `dt <= acoustic_time_step_fraction * h_s / c_s` (fraction;
    /// `h_s` the smoothing length, half the support radius, as in Monaghan's and Becker and
    /// Teschner's condition). Default 0.4 (docs/methods.md section 2).
    pub acoustic_time_step_fraction: Real,
    /// Mirror the pressure onto boundary particles (`p_b = p_i`, `rho_b = rho0`; docs/methods.md
    /// section 4) instead of the one-sided variational term. Default false: the mirrored term
    /// is not conservative and injects energy (see the module docs).
    pub mirror_boundary_pressure: bool,
}

impl Default for WcsphParams {
    fn default() -> Self {
        Self {
            stiffness_pa: 50_000.0,
            max_mach_number: Some(0.1),
            exponent: 7.0,
            acoustic_time_step_fraction: 0.4,
            mirror_boundary_pressure: false,
        }
    }
}

impl WcsphParams {
    /// Checks every range; errors name the key as `{path}.field`.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        validate::positive(path, "stiffness_pa", self.stiffness_pa, "stiffness in Pa")?;
        if !(self.exponent >= 1.0 && self.exponent <= 20.0) {
            return Err(SimError::invalid(
                format!("{path}.exponent"),
                self.exponent,
                "an exponent in [1, 20] (7 for water)",
            ));
        }
        if let Some(m) = self.max_mach_number
            && !(m > 0.0 && m <= 1.0)
        {
            return Err(SimError::invalid(
                format!("{path}.max_mach_number"),
                m,
                "a Mach number in (0, 1] (0.1 for 1 % density error), or null to keep stiffness_pa",
            ));
        }
        validate::fraction(
            path,
            "acoustic_time_step_fraction",
            self.acoustic_time_step_fraction,
            false,
        )?;
        Ok(())
    }

    /// The Tait pressure `k ((max(rho, rho0) / rho0)^gamma - 1)` (Pa).
    #[inline]
    pub fn pressure_pa(&self, density_kg_m3: Real, rest_density_kg_m3: Real) -> Real {
        let ratio = (density_kg_m3 / rest_density_kg_m3).max(1.0);
        self.stiffness_pa * (ratio.powf(self.exponent) - 1.0)
    }

    /// The sound speed at rest `c_s = sqrt(k gamma / rho0)` (m/s).
    pub fn sound_speed_m_s(&self, rest_density_kg_m3: Real) -> Real {
        (self.stiffness_pa * self.exponent / rest_density_kg_m3).sqrt()
    }

    /// The stiffness (Pa) for a scene whose speed scale is `reference_speed_m_s`:
    /// `stiffness_pa`, raised to `rho0 (v_ref / M)^2 / gamma` if that is larger (see
    /// `max_mach_number`).
    pub fn stiffness_for_pa(&self, rest_density_kg_m3: Real, reference_speed_m_s: Real) -> Real {
        match self.max_mach_number {
            Some(mach) if reference_speed_m_s.is_finite() => {
                let sound = reference_speed_m_s / mach;
                self.stiffness_pa
                    .max(rest_density_kg_m3 * sound * sound / self.exponent)
            }
            _ => self.stiffness_pa,
        }
    }
}

/// The WCSPH pressure solver. `WcsphSolver::default()` runs with [`WcsphParams::default`].
#[derive(Clone, Debug, Default)]
pub struct WcsphSolver {
    params: WcsphParams,
    /// `params` with the stiffness `init` chose for the scene's speed scale.
    active: WcsphParams,
    pressure_field: Option<FieldId>,
    /// `p_i / rho_i^2` of the current step (m^5 / (kg s^2)).
    p_over_rho2: Vec<Real>,
}

impl WcsphSolver {
    /// A solver with validated parameters.
    pub fn new(params: WcsphParams) -> Result<Self, SimError> {
        params.validate("pressure")?;
        Ok(Self {
            active: params.clone(),
            params,
            ..Self::default()
        })
    }

    /// The parameters as given.
    pub fn params(&self) -> &WcsphParams {
        &self.params
    }

    /// The stiffness in use (Pa): `stiffness_pa`, raised by `init` for a fast scene
    /// ([`WcsphParams::stiffness_for_pa`]).
    pub fn stiffness_pa(&self) -> Real {
        self.active.stiffness_pa
    }

    fn pressure_field(&mut self, fluid: &mut Fluid) -> Result<FieldId, SimError> {
        match self.pressure_field {
            Some(id) => Ok(id),
            None => Ok(*self.pressure_field.insert(fluid.register_scalar_field(PRESSURE_FIELD)?)),
        }
    }
}

impl PressureSolver for WcsphSolver {
    fn name(&self) -> &'static str {
        "wcsph"
    }

    /// Registers `pressure` and sets the stiffness for the scene's speed scale
    /// ([`WcsphParams::stiffness_for_pa`]).
    fn init(&mut self, ctx: &mut InitContext<'_>) -> Result<(), SimError> {
        self.pressure_field = Some(ctx.fluid.register_scalar_field(PRESSURE_FIELD)?);
        let stiffness = self
            .params
            .stiffness_for_pa(ctx.fluid.rest_density(), ctx.reference_speed_m_s);
        self.active = WcsphParams {
            stiffness_pa: stiffness,
            ..self.params.clone()
        };
        Ok(())
    }

    /// `acoustic_time_step_fraction * h / c_s` (s).
    fn max_time_step_s(&self, ctx: &StepContext<'_>) -> Option<Real> {
        let c = self.active.sound_speed_m_s(ctx.fluid.rest_density());
        // The smoothing length of the cubic spline with support 2 h_s.
        let smoothing_length = 0.5 * ctx.kernel.support_radius();
        Some(self.active.acoustic_time_step_fraction * smoothing_length / c)
    }

    /// Pressures from the current densities, then `v_i += dt a_i` with the acceleration of the
    /// module docs. Reports one iteration, the current mean compression as the error, no
    /// tolerance (0) and `converged`: the scheme is explicit.
    fn project(&mut self, ctx: &mut StepContext<'_>) -> Result<SolveReport, SimError> {
        let field = self.pressure_field(ctx.fluid)?;
        let n = ctx.fluid.len();
        let dt = ctx.dt;
        let rho0 = ctx.fluid.rest_density();
        let m = ctx.fluid.particle_mass();
        let params = &self.active;
        self.p_over_rho2.resize(n, 0.0);

        let rho = &ctx.fluid.densities;
        let pressure = ctx.fluid.fields.scalar_mut(field);
        pressure
            .par_iter_mut()
            .zip(self.p_over_rho2.par_iter_mut())
            .enumerate()
            .for_each(|(i, (p, q))| {
                *p = params.pressure_pa(rho[i], rho0);
                *q = *p / (rho[i] * rho[i]);
            });

        let nb = ctx.neighbors;
        let volb = &ctx.boundary.volumes;
        let q = &self.p_over_rho2;
        let pressure = ctx.fluid.fields.scalar(field);
        let inv_rho0_2 = 1.0 / (rho0 * rho0);
        let mirror = self.active.mirror_boundary_pressure;
        ctx.fluid.velocities.par_iter_mut().enumerate().for_each(|(i, v)| {
            let qi = q[i];
            let mut fluid = Vec3::zeros();
            for k in nb.fluid.range(i) {
                let j = nb.fluid.indices[k] as usize;
                fluid += nb.fluid.gradients[k] * (qi + q[j]);
            }
            let mut solid = Vec3::zeros();
            for k in nb.boundary.range(i) {
                let b = nb.boundary.indices[k] as usize;
                solid += nb.boundary.gradients[k] * volb[b];
            }
            let boundary_term = if mirror { qi + pressure[i] * inv_rho0_2 } else { qi };
            *v -= (fluid * m + solid * (rho0 * boundary_term)) * dt;
        });

        let error = mean_positive(n, |i| rho[i] / rho0 - 1.0);
        Ok(SolveReport {
            iterations: 1,
            error_percent: (error * 100.0) as Real,
            tolerance_percent: 0.0,
            converged: true,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{compressed_block, context};

    #[test]
    fn state_equation_values() {
        let p = WcsphParams::default();
        assert_eq!(p.pressure_pa(1000.0, 1000.0), 0.0);
        assert_eq!(p.pressure_pa(900.0, 1000.0), 0.0, "no tension");
        let expected = 50_000.0 * (1.01_f64.powi(7) - 1.0);
        assert!((p.pressure_pa(1010.0, 1000.0) as f64 - expected).abs() < 1e-4 * expected);
        // Linearised: p ~ k gamma (rho / rho0 - 1) = c_s^2 rho0 (rho / rho0 - 1).
        let c = p.sound_speed_m_s(1000.0);
        assert!((c - (350.0 as Real).sqrt()).abs() < 1e-4);
        let small = p.pressure_pa(1000.1, 1000.0);
        assert!((small - c * c * 0.1).abs() < 1e-3 * c * c * 0.1, "{small}");
    }

    #[test]
    fn validation_names_the_key() {
        assert!(WcsphParams::default().validate("pressure").is_ok());
        for (bad, key) in [
            (
                WcsphParams {
                    stiffness_pa: -1.0,
                    ..WcsphParams::default()
                },
                "x.stiffness_pa",
            ),
            (
                WcsphParams {
                    exponent: 0.5,
                    ..WcsphParams::default()
                },
                "x.exponent",
            ),
            (
                WcsphParams {
                    acoustic_time_step_fraction: 2.0,
                    ..WcsphParams::default()
                },
                "x.acoustic_time_step_fraction",
            ),
            (
                WcsphParams {
                    max_mach_number: Some(0.0),
                    ..WcsphParams::default()
                },
                "x.max_mach_number",
            ),
            (
                WcsphParams {
                    max_mach_number: Some(1.5),
                    ..WcsphParams::default()
                },
                "x.max_mach_number",
            ),
        ] {
            let msg = bad.validate("x").unwrap_err().to_string();
            assert!(msg.contains(key), "{msg}");
            assert!(WcsphSolver::new(bad).is_err());
        }
        assert!(serde_json::from_str::<WcsphParams>(r#"{"stiffness": 1.0}"#).is_err());
        let p: WcsphParams = serde_json::from_str(r#"{"stiffness_pa": 1000.0}"#).unwrap();
        assert_eq!((p.stiffness_pa, p.exponent), (1000.0, 7.0));
    }

    /// A scene faster than a tenth of the default sound speed gets the stiffness whose sound
    /// speed is ten times its speed scale; a slower one keeps `stiffness_pa`; `null` keeps
    /// it always.
    #[test]
    fn stiffness_keeps_the_mach_number_of_the_scene_at_most_a_tenth() {
        let p = WcsphParams::default();
        assert_eq!(p.stiffness_for_pa(1000.0, 0.0), 50_000.0);
        assert_eq!(p.stiffness_for_pa(1000.0, 1.0), 50_000.0, "c_s 18.7 m/s > 10 m/s");
        // The propeller's blade tips at 6.28 m/s: c_s 62.8 m/s.
        let tip = 4.0 * std::f64::consts::PI as Real * 0.5;
        let fast = WcsphParams {
            stiffness_pa: p.stiffness_for_pa(1000.0, tip),
            ..p.clone()
        };
        let c = fast.sound_speed_m_s(1000.0);
        assert!((c - 10.0 * tip).abs() < 1e-4 * c, "{c}");
        let fixed = WcsphParams {
            max_mach_number: None,
            ..p.clone()
        };
        assert_eq!(fixed.stiffness_for_pa(1000.0, tip), 50_000.0);
        // `init` applies it from the context's speed scale, and the acoustic limit follows.
        let mut case = compressed_block(false);
        let mut solver = WcsphSolver::default();
        solver
            .init(&mut InitContext {
                fluid: &mut case.fluid,
                boundary: &case.boundary,
                neighbors: &case.neighbors,
                kernel: &case.kernel,
                seed: 0,
                reference_speed_m_s: tip,
            })
            .unwrap();
        assert_eq!(solver.stiffness_pa(), fast.stiffness_pa);
        let dt = solver.max_time_step_s(&context(&mut case)).unwrap();
        let expected = 0.4 * 0.02 / (10.0 * tip);
        assert!((dt - expected).abs() < 1e-4 * expected, "{dt} vs {expected}");
    }

    #[test]
    fn acoustic_limit_is_point_four_smoothing_lengths_over_c() {
        let mut case = compressed_block(false);
        let solver = WcsphSolver::default();
        let ctx = context(&mut case);
        let dt = solver.max_time_step_s(&ctx).unwrap();
        // Support radius 0.04 m: smoothing length 0.02 m.
        let expected = 0.4 * 0.02 / (350.0 as Real).sqrt();
        assert!((dt - expected).abs() < 1e-6 * expected, "{dt} vs {expected}");
    }

    /// The fluid-fluid pressure forces are pairwise antisymmetric: without boundaries the total
    /// momentum change is zero, and a compressed block is pushed apart.
    #[test]
    fn pressure_forces_conserve_momentum_and_expand_a_compressed_block() {
        let mut case = compressed_block(false);
        let mut solver = WcsphSolver::default();
        let mut ctx = context(&mut case);
        let report = solver.project(&mut ctx).unwrap();
        assert!(report.error_percent > 1.0 && report.converged);
        let f = &case.fluid;
        let total: Vec3 = f.velocities.iter().sum();
        let scale: Real = f.velocities.iter().map(|v| v.norm()).sum();
        assert!(total.norm() < 1e-4 * scale, "net momentum {total:?} of {scale}");
        let centre: Vec3 = f.positions.iter().sum::<Vec3>() / f.len() as Real;
        let outward: Real = f
            .positions
            .iter()
            .zip(&f.velocities)
            .map(|(x, v)| (x - centre).dot(v))
            .sum();
        assert!(outward > 0.0);
        // The pressure field holds the Tait pressure of each particle.
        let id = f.fields.find(PRESSURE_FIELD).unwrap();
        for i in 0..f.len() {
            assert_eq!(
                f.fields.scalar(id)[i],
                solver.params.pressure_pa(f.densities[i], 1000.0)
            );
        }
    }
}
