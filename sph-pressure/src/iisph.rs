//! IISPH, implicit incompressible SPH (Ihmsen, Cornelis, Solenthaler, Horvath and Teschner
//! 2014), as in docs/methods.md section 5.
//!
//! Work in `rho_hat = rho / rho0` and `p_hat = p / rho0` (m^2/s^2), so the physical pressure
//! is `p = rho0 p_hat` (Pa), and with rest volumes `V0 = m / rho0`:
//!
//! - advection: `rho_adv_i = rho_hat_i + dt sum_j V0 (v*_i - v*_j) . ∇W_ij + dt sum_b V_b (v*_i - v_b) . ∇W_ib`;
//! - `d_ii = -sum_j (V0 / rho_hat_i^2) ∇W_ij - sum_b (V_b / rho_hat_i^2) ∇W_ib` (the acceleration
//!   of `i` per unit of its own pressure) and `d_ji = (V0 / rho_hat_i^2) ∇W_ij` (that of `j`);
//! - `a_ii = sum_j V0 (d_ii - d_ji) . ∇W_ij + sum_b V_b d_ii . ∇W_ib`, the diagonal of the
//!   system `dt^2 (a_ii p_hat_i + sigma_i) = 1 - rho_adv_i`;
//! - two sweeps per iteration: (a) `s_i = sum_j d_ij p_j = -sum_j (V0 / rho_hat_j^2) p_hat_j ∇W_ij`;
//!   (b) `sigma_i = sum_j V0 (s_i - d_jj p_hat_j - (s_j - d_ji p_hat_i)) . ∇W_ij + sum_b V_b s_i . ∇W_ib`.
//!   Neighbours of neighbours enter only through the stored `s_j`: never a triple loop. With
//!   `S_i = sum_j V0 ∇W_ij + sum_b V_b ∇W_ib`, taken once per step, (b) is regrouped as
//!   `s_i . S_i - V0 sum_j a_j . ∇W_ij + V0^2 p_hat_i / rho_hat_i^2 sum_j |∇W_ij|^2`
//!   (`a_j = d_jj p_hat_j + s_j`), so that the iteration sweeps the fluid pairs only, one
//!   gathered vector per pair (each fluid sum in the fixed four-way order of
//!   `sph_core::reduce::pair_sum`);
//! - relaxed Jacobi: `p_hat_i <- max((1 - omega) p_hat_i + omega (1 - rho_adv_i - dt^2 sigma_i) / (a_ii dt^2), 0)`
//!   where `|a_ii dt^2| > 1e-9`, else 0;
//! - pressure acceleration `a_i = d_ii p_hat_i + s_i
//!   = -sum_j V0 (p_hat_i / rho_hat_i^2 + p_hat_j / rho_hat_j^2) ∇W_ij - sum_b V_b (p_hat_i / rho_hat_i^2) ∇W_ib`
//!   (Akinci's one-sided boundary pressure).
//!
//! **The boundary term of `a_ii` has no `d_bi`.** The original plan (after SPlisHSPlasH's
//! `TimeStepIISPH`; `docs/methods.md` section 5 records it) wrote `sum_b V_b (d_ii - d_bi) . ∇W_ib` with `d_bi = (V_i / rho_hat_i^2) ∇W_ib`,
//! as if a boundary particle were displaced by the fluid's pressure. It is not (the boundary
//! is one-sided and moves kinematically), and `sigma_i` carries no matching term, so with
//! `d_bi` the fixed point of the iteration solves
//! `dt^2 (A p)_i = 1 - rho_adv_i + dt^2 |delta_i| p_hat_i`, `delta_i = sum_b V_b V0 |∇W_ib|^2 / rho_hat_i^2`,
//! instead of the system whose residual is the density error, and an error estimate built
//! from the same `a_ii` reports convergence while the fluid at the walls stays compressed.
//! Measured with `d_bi`: on the compressed block on a floor of this crate's tests the solve
//! reports 0.009 % and leaves 0.63 %; on the settled hydrostatic tank of sph-scenes'
//! `pressure_hydrostatic` test it predicts 0.0016 % and the step ends at 0.0094 %. With
//! the exact diagonal used here, `a_ii p_hat_i + sigma_i` is exactly `(A p)_i`, so the error
//! the solver reports is the compression the next step measures, and the iteration is the
//! DFSPH density solve in the variable `p_hat = rho_hat^2 kappa` (the DFSPH factor is
//! `f_i = -1 / (a_ii rho_hat_i^2)`).

use crate::advection::DensityRate;
use crate::iteration::{Relaxation, StopRule, iterate, mean_positive};
use crate::{PRESSURE_FIELD, validate};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sph_core::pair_sums::{PairSums, measure_vorticity_and_pair_sums};
use sph_core::reduce::pair_sum;
use sph_core::{
    FieldId, Fluid, InitContext, Neighborhood, PressureSolver, Real, SimError, SolveReport, StepContext, Vec3,
};

/// Below this `|a_ii dt^2|` (s^2/m^2; times `p_hat` it is a fraction of rho0) a particle has
/// no neighbours to push against and gets zero pressure (docs/methods.md section 5).
const MIN_DIAGONAL: Real = 1.0e-9;

/// IISPH's parameters (the scene file's `{"type": "iisph", ...}` block).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IisphParams {
    /// Stop when the mean predicted compression is at most this, in percent of rho0.
    /// Default 0.01 % (docs/methods.md section 5; the same as DFSPH, so that the two compare).
    pub max_density_error_percent: Real,
    /// Iterations (two sweeps each) at least. Default 2 (docs/methods.md section 5): the first
    /// iteration from a warm start can meet the tolerance by accident.
    pub min_iterations: u32,
    /// Iterations at most. Default 100; a step that hits it is reported.
    pub max_iterations: u32,
    /// Relaxation omega (fraction). Default 0.5, Ihmsen et al.'s value.
    pub relaxation_fraction: Real,
    /// Warm start: the solve starts from this fraction of the previous step's pressure.
    /// Default 0.5, Ihmsen et al.'s initial guess.
    pub warm_start_fraction: Real,
}

impl Default for IisphParams {
    fn default() -> Self {
        Self {
            max_density_error_percent: 0.01,
            min_iterations: 2,
            max_iterations: 100,
            relaxation_fraction: 0.5,
            warm_start_fraction: 0.5,
        }
    }
}

impl IisphParams {
    /// Checks every range; errors name the key as `{path}.field`.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        validate::tolerance_percent(path, "max_density_error_percent", self.max_density_error_percent)?;
        validate::iteration_range(
            path,
            "min_iterations",
            self.min_iterations,
            "max_iterations",
            self.max_iterations,
        )?;
        validate::fraction(path, "relaxation_fraction", self.relaxation_fraction, false)?;
        validate::fraction(path, "warm_start_fraction", self.warm_start_fraction, true)?;
        Ok(())
    }
}

/// Per-step buffers, resized (not reallocated) to the particle count.
#[derive(Clone, Debug, Default)]
struct IisphScratch {
    /// `1 / rho_hat_i^2`.
    inv_rho_hat2: Vec<Real>,
    /// `d_ii`, the acceleration per unit of the particle's own `p_hat` (1/m).
    d_ii: Vec<Vec3>,
    /// `a_ii` (1/m^2).
    a_ii: Vec<Real>,
    /// `rho_adv_i` (fraction of rho0).
    rho_adv: Vec<Real>,
    /// The unknowns `p_hat` (m^2/s^2).
    p_hat: Vec<Real>,
    /// `s_i = sum_j d_ij p_j` (m/s^2).
    s: Vec<Vec3>,
    /// `p_hat_i / rho_hat_i^2`, kept with `p_hat` (m^2/s^2).
    scaled_p: Vec<Real>,
    /// `d_ii p_hat_i + s_i`, the pressure acceleration of the current iterate (m/s^2).
    accel: Vec<Vec3>,
    /// `sum_j |∇W_ij|^2` (1/m^8).
    grad_sq: Vec<Real>,
    /// `sigma_i` (1/s^2).
    sigma: Vec<Real>,
    /// `S_i = sum_j V0 ∇W_ij + sum_b V_b ∇W_ib` (1/m), so that the iteration's own and
    /// boundary terms read no pair.
    gradient_sums: Vec<Vec3>,
    /// The pair sums when the step context brings none (a caller outside `Simulation`).
    own_sums: PairSums,
    /// See `own_sums`.
    own_vorticity: Vec<Vec3>,
}

impl IisphScratch {
    fn resize(&mut self, n: usize) {
        self.inv_rho_hat2.resize(n, 0.0);
        self.d_ii.resize(n, Vec3::zeros());
        self.a_ii.resize(n, 0.0);
        self.rho_adv.resize(n, 0.0);
        self.p_hat.resize(n, 0.0);
        self.s.resize(n, Vec3::zeros());
        self.scaled_p.resize(n, 0.0);
        self.accel.resize(n, Vec3::zeros());
        self.grad_sq.resize(n, 0.0);
        self.sigma.resize(n, 0.0);
        self.gradient_sums.resize(n, Vec3::zeros());
    }
}

/// The IISPH pressure solver. `IisphSolver::default()` runs with [`IisphParams::default`].
#[derive(Clone, Debug, Default)]
pub struct IisphSolver {
    params: IisphParams,
    pressure_field: Option<FieldId>,
    scratch: IisphScratch,
}

impl IisphSolver {
    /// A solver with validated parameters.
    pub fn new(params: IisphParams) -> Result<Self, SimError> {
        params.validate("pressure")?;
        Ok(Self {
            params,
            ..Self::default()
        })
    }

    /// The parameters.
    pub fn params(&self) -> &IisphParams {
        &self.params
    }

    fn pressure_field(&mut self, fluid: &mut Fluid) -> Result<FieldId, SimError> {
        match self.pressure_field {
            Some(id) => Ok(id),
            None => Ok(*self.pressure_field.insert(fluid.register_scalar_field(PRESSURE_FIELD)?)),
        }
    }
}

/// The iteration over the sweeps (a) and (b) of the module docs.
struct IisphSolve<'a> {
    nb: &'a Neighborhood,
    gradient_sums: &'a [Vec3],
    rest_volume: Real,
    dt2: Real,
    omega: Real,
    inv_rho_hat2: &'a [Real],
    d_ii: &'a [Vec3],
    a_ii: &'a [Real],
    rho_adv: &'a [Real],
    grad_sq: &'a [Real],
    p_hat: &'a mut [Real],
    scaled_p: &'a mut [Real],
    s: &'a mut [Vec3],
    accel: &'a mut [Vec3],
    sigma: &'a mut [Real],
}

impl Relaxation for IisphSolve<'_> {
    fn evaluate(&mut self) -> f64 {
        let nb = self.nb;
        let (v0, own) = (self.rest_volume, self.gradient_sums);
        let (inv, d_ii, grad_sq) = (self.inv_rho_hat2, self.d_ii, self.grad_sq);
        // Sweep (a): s_i = sum_j d_ij p_j = -V0 sum_j (p_j / rho_hat_j^2) ∇W_ij, and with it the
        // acceleration of the iterate, d_ii p_i + s_i.
        let (p_hat, scaled_p) = (&*self.p_hat, &*self.scaled_p);
        self.s
            .par_iter_mut()
            .zip(self.accel.par_iter_mut())
            .enumerate()
            .for_each(|(i, (s, a))| {
                let r = nb.fluid.range(i);
                let (idx, grad) = (&nb.fluid.indices[r.clone()], &nb.fluid.gradients[r]);
                let sum = pair_sum(idx, grad, Vec3::zeros(), |j, g| g * scaled_p[j]);
                *s = -sum * v0;
                *a = d_ii[i] * p_hat[i] + *s;
            });
        // Sweep (b): sigma_i, the off-diagonal part of (A p)_i:
        //   sum_j V0 (s_i - d_jj p_j - (s_j - d_ji p_i)) . ∇W_ij + sum_b V_b s_i . ∇W_ib
        // = s_i . S_i - V0 sum_j a_j . ∇W_ij + V0^2 p_i / rho_hat_i^2 sum_j |∇W_ij|^2,
        // with d_ji = V0 / rho_hat_i^2 ∇W_ij: one gathered vector per pair instead of three.
        let (s, accel) = (&*self.s, &*self.accel);
        self.sigma.par_iter_mut().enumerate().for_each(|(i, sigma)| {
            let r = nb.fluid.range(i);
            let (idx, grad) = (&nb.fluid.indices[r.clone()], &nb.fluid.gradients[r]);
            let fluid = pair_sum(idx, grad, 0.0, |j, g| accel[j].dot(g));
            *sigma = s[i].dot(&own[i]) - v0 * fluid + v0 * v0 * inv[i] * p_hat[i] * grad_sq[i];
        });
        let (dt2, a_ii, sigma, rho_adv) = (self.dt2, self.a_ii, &*self.sigma, self.rho_adv);
        mean_positive(p_hat.len(), |i| {
            dt2 * (a_ii[i] * p_hat[i] + sigma[i]) - (1.0 - rho_adv[i])
        })
    }

    fn update(&mut self) {
        let (dt2, omega) = (self.dt2, self.omega);
        let (a_ii, sigma, rho_adv) = (self.a_ii, &*self.sigma, self.rho_adv);
        let inv = self.inv_rho_hat2;
        self.p_hat
            .par_iter_mut()
            .zip(self.scaled_p.par_iter_mut())
            .enumerate()
            .for_each(|(i, (p, scaled))| {
                let denominator = a_ii[i] * dt2;
                *p = if denominator.abs() > MIN_DIAGONAL {
                    ((1.0 - omega) * *p + omega * (1.0 - rho_adv[i] - dt2 * sigma[i]) / denominator).max(0.0)
                } else {
                    0.0
                };
                *scaled = inv[i] * *p;
            });
    }
}

impl PressureSolver for IisphSolver {
    fn name(&self) -> &'static str {
        "iisph"
    }

    fn init(&mut self, ctx: &mut InitContext<'_>) -> Result<(), SimError> {
        self.pressure_field = Some(ctx.fluid.register_scalar_field(PRESSURE_FIELD)?);
        Ok(())
    }

    /// The pressure solve of the module docs on the predicted velocities; then
    /// `v_i += dt a_i` and `pressure = rho0 p_hat`, which is also the next warm start.
    fn project(&mut self, ctx: &mut StepContext<'_>) -> Result<SolveReport, SimError> {
        let pressure = self.pressure_field(ctx.fluid)?;
        let n = ctx.fluid.len();
        let dt = ctx.dt;
        let tolerance_percent = self.params.max_density_error_percent;
        if n == 0 || !(dt.is_finite() && dt > 0.0) {
            return Ok(SolveReport {
                tolerance_percent,
                ..SolveReport::none()
            });
        }
        let sc = &mut self.scratch;
        sc.resize(n);
        let nb = ctx.neighbors;
        let rho0 = ctx.fluid.rest_density();
        let v0 = ctx.fluid.rest_volume();
        let rho = &ctx.fluid.densities;

        // 1/rho_hat^2, d_ii, a_ii (every term of a_ii is particle i's own) and rho_adv. The
        // gradient sums are the step's pair sums (sequential sums over the same lists, as a
        // loop here would take them: the pair lists and positions have not changed since
        // they were measured; the sweeps below sum in `pair_sum`'s four-way order, so the
        // two agree to rounding), so this pass reads the pairs once, for the density rate of
        // v*.
        let sums = match ctx.pair_sums.filter(|s| s.len() == n) {
            Some(sums) => sums,
            None => {
                measure_vorticity_and_pair_sums(ctx.fluid, ctx.boundary, nb, &mut sc.own_vorticity, &mut sc.own_sums);
                &sc.own_sums
            }
        };
        let rate = DensityRate::new(nb, &ctx.fluid.velocities, ctx.boundary, v0);
        sc.inv_rho_hat2
            .par_iter_mut()
            .zip(sc.d_ii.par_iter_mut())
            .zip(sc.a_ii.par_iter_mut())
            .zip(sc.rho_adv.par_iter_mut())
            .zip(sc.grad_sq.par_iter_mut())
            .zip(sc.gradient_sums.par_iter_mut())
            .enumerate()
            .for_each(|(i, (((((inv, d), a), adv), gsq), own))| {
                let rho_hat = rho[i] / rho0;
                *inv = 1.0 / (rho_hat * rho_hat);
                let (grad_sum, sum_sq) = (sums.volume_gradient[i], sums.gradient_squared[i]);
                *own = grad_sum;
                *d = -grad_sum * *inv;
                // sum_j V0 (d_ii - d_ji) . ∇W_ij + sum_b V_b d_ii . ∇W_ib
                //   = d_ii . (sum_j V0 ∇W_ij + sum_b V_b ∇W_ib) - V0^2 / rho_hat_i^2 sum_j |∇W_ij|^2.
                *a = d.dot(&grad_sum) - v0 * v0 * *inv * sum_sq;
                *gsq = sum_sq;
                *adv = rho_hat + dt * rate.at(i);
            });

        let warm = self.params.warm_start_fraction / rho0;
        let stored = ctx.fluid.fields.scalar(pressure);
        let inv = &sc.inv_rho_hat2;
        sc.p_hat
            .par_iter_mut()
            .zip(sc.scaled_p.par_iter_mut())
            .zip(stored.par_iter())
            .enumerate()
            .for_each(|(i, ((p, scaled), &s))| {
                *p = warm * s;
                *scaled = inv[i] * *p;
            });

        let mut solve = IisphSolve {
            nb,
            gradient_sums: &sc.gradient_sums,
            rest_volume: v0,
            dt2: dt * dt,
            omega: self.params.relaxation_fraction,
            inv_rho_hat2: &sc.inv_rho_hat2,
            d_ii: &sc.d_ii,
            a_ii: &sc.a_ii,
            rho_adv: &sc.rho_adv,
            grad_sq: &sc.grad_sq,
            p_hat: &mut sc.p_hat,
            scaled_p: &mut sc.scaled_p,
            s: &mut sc.s,
            accel: &mut sc.accel,
            sigma: &mut sc.sigma,
        };
        let rule = StopRule {
            min_iterations: self.params.min_iterations,
            max_iterations: self.params.max_iterations,
            tolerance: tolerance_percent as f64 * 0.01,
        };
        let outcome = iterate(rule, &mut solve);

        // The last evaluation's acceleration belongs to the final p_hat: a_i = d_ii p_hat_i + s_i.
        let (accel, p_hat) = (&sc.accel, &sc.p_hat);
        ctx.fluid
            .velocities
            .par_iter_mut()
            .zip(accel.par_iter())
            .for_each(|(v, a)| *v += a * dt);
        ctx.fluid
            .fields
            .scalar_mut(pressure)
            .par_iter_mut()
            .zip(p_hat.par_iter())
            .for_each(|(p, &ph)| *p = rho0 * ph);

        Ok(SolveReport {
            iterations: outcome.iterations,
            error_percent: (outcome.error * 100.0) as Real,
            tolerance_percent,
            converged: outcome.converged,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{compressed_block, predicted_compression, run_project};

    #[test]
    fn defaults_validate_and_bad_values_name_their_key() {
        assert!(IisphParams::default().validate("pressure").is_ok());
        let bad = IisphParams {
            max_density_error_percent: -1.0,
            ..IisphParams::default()
        };
        let msg = bad.validate("scene.pressure").unwrap_err().to_string();
        assert!(msg.contains("scene.pressure.max_density_error_percent"), "{msg}");
        let bad = IisphParams {
            min_iterations: 5,
            max_iterations: 3,
            ..IisphParams::default()
        };
        let msg = bad.validate("p").unwrap_err().to_string();
        assert!(
            msg.contains("p.min_iterations") && msg.contains("max_iterations (3)"),
            "{msg}"
        );
        let bad = IisphParams {
            relaxation_fraction: 0.0,
            ..IisphParams::default()
        };
        assert!(
            bad.validate("p")
                .unwrap_err()
                .to_string()
                .contains("p.relaxation_fraction")
        );
        assert!(IisphSolver::new(bad).is_err());
    }

    #[test]
    fn serde_fills_defaults_and_refuses_unknown_keys() {
        let p: IisphParams = serde_json::from_str(r#"{"max_iterations": 50}"#).unwrap();
        assert_eq!(p.max_iterations, 50);
        assert_eq!(p.min_iterations, IisphParams::default().min_iterations);
        assert!(serde_json::from_str::<IisphParams>(r#"{"max_error": 0.1}"#).is_err());
        let back: IisphParams = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
    }

    /// A compressed block resting on a floor, no gravity: one projection removes the predicted
    /// compression to the tolerance, measured independently of the solver's own estimate.
    #[test]
    fn removes_the_predicted_compression_of_a_compressed_block_on_a_floor() {
        for with_floor in [false, true] {
            let mut case = compressed_block(with_floor);
            let before = predicted_compression(&case, 0.0);
            let mut solver = IisphSolver::default();
            let report = run_project(&mut case, &mut solver);
            let after = predicted_compression(&case, case.dt);
            assert!(before > 1.0, "the block starts compressed: {before} %");
            assert!(report.converged, "{report:?}");
            assert!(report.iterations >= 2);
            assert!(
                after <= report.tolerance_percent as f64 * 1.0001 + 1e-6,
                "floor {with_floor}: predicted compression {after} % after the solve, report {report:?}"
            );
            // The solver's own error is the independently measured one.
            assert!(
                (after - report.error_percent as f64).abs() < 1e-3 * report.tolerance_percent as f64 + 1e-6,
                "floor {with_floor}: measured {after} %, reported {} %",
                report.error_percent
            );
        }
    }
}
