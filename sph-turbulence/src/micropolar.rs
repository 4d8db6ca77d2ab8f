//! Micropolar SPH, MPSPH (Bender, Koschier, Kugelstadt and Weiler 2019, "Turbulent
//! micropolar SPH fluids with foam"; `docs/methods.md` section 7): every particle carries a
//! micro-rotation `w_i` (angular velocity, 1/s) coupled to the flow's vorticity. Explicitly,
//! in the non-pressure phase:
//!
//! - `a_i += (nu_t / rho_i) sum_j m_j (w_i - w_j) x grad W_ij` (`nu_t curl w`), plus the
//!   boundary term `(nu_t / rho_i) rho0 V_b w_i x grad W_ib` (`w_b = 0`, also on moving
//!   walls), weighted by the wall's friction;
//! - `dw_i/dt = Theta^-1 nu_t (curl v)_i - 2 Theta^-1 nu_t w_i - (Theta^-1 zeta / dt) sum_j V_j (w_i - w_j) W_ij`,
//!   with `(curl v)_i = (1 / rho_i) sum_j m_j (v_i - v_j) x grad W_ij` weighted as the
//!   acceleration's `curl w` is, and the boundary term
//!   `Theta^-1 nu_t (rho0 V_b / rho_i) (v_i - v_b) x grad W_ib`;
//! - `w_i += dt dw_i/dt` once every particle's rate is known (double buffer).
//!
//! Bender et al. keep the coupling without Eringen's vortex viscosity `nu_t lap v`, and that
//! published form (the default) is not dissipative: the exchange `nu_t (curl v - 2 w)` acts
//! as a negative viscosity of `nu_t / 2` where `w` is near `curl v / 2`, and feeds the flow
//! whenever `nu_t / 2` exceeds the effective viscosity. With `vortex_viscosity` the term is
//! kept and the coupling only dissipates: in the continuum the power of the `nu_t` terms is
//! `-nu_t int ((curl v - w)^2 + w^2) dV <= 0` (Eringen 1966; `docs/methods.md` section 7 has
//! the measured energies of both forms). `nu_t` is a large viscosity (0.05 to 0.15 m^2/s in
//! the papers' units, where water's is 1e-6), far beyond an explicit step's stability limit
//! `dt < 0.1 d^2 / nu`, so the term is applied implicitly in `correct_velocities`, once `dt`
//! is known: `(1 - dt nu_t L) v = v*` with the scalar SPH Laplacian
//! `L v_i = sum_j c_ij (v_j - v_i)`, `c_ij = (V_i + V_j) |x_ij . grad W_ij| / (|x_ij|^2 + 0.01 h^2)`
//! (Brookshaw 1985, with the volumes averaged so that `c_ij = c_ji`), solved by conjugate
//! gradients. `1 - dt nu_t L` is then symmetric positive definite with eigenvalues of its
//! inverse in (0, 1]: the solve conserves momentum and cannot add kinetic energy whatever
//! `dt nu_t / d^2`.
//!
//! The rates are taken from `u(n)` in `add_accelerations`; the update of `w` needs this
//! step's `dt`, which is chosen after the accelerations, so it is applied in
//! `correct_velocities` (which changes the velocities only with `vortex_viscosity`).

use crate::validation::non_negative;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sph_core::reduce::sum_f64;
use sph_core::{
    Boundary, FieldId, Fluid, InitContext, Neighborhood, Real, SimError, StepContext, TurbulenceModel, Vec3,
};

/// The relative residual `|v* - (1 - s L) v| / |v*|` at which the implicit vortex viscosity
/// stops.
const VORTEX_VISCOSITY_TOLERANCE: f64 = 1e-5;
/// The most conjugate-gradient iterations of one implicit vortex-viscosity solve (counted
/// in `vortex_viscosity_iterations`).
const VORTEX_VISCOSITY_MAX_ITERATIONS: usize = 200;

/// The name of the micro-rotation field (1/s).
pub const MICRO_ROTATION_FIELD: &str = "micro_rotation";

/// The parameters of [`MicropolarModel`] (defaults of SPlisHSPlasH's micropolar model).
///
/// In SI units `nu_t` is m^2/s, `Theta^-1` 1/m^2 and `zeta` m^2 (as the per-step increment
/// uses it). The papers give them at the resolution of their scenes, so the three
/// coefficients are read at `reference_particle_radius_m` and scaled to the simulation's
/// particle radius `r` as a Froude-similar flow is (lengths by `l = r / r_ref`, times by
/// `sqrt(l)`): `nu_t` by `l^1.5`, `Theta^-1` by `l^-2`, `zeta` by `l^2`
/// ([`MicropolarCoefficients::scaled`]; `docs/methods.md` section 7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MicropolarParams {
    /// The transfer coefficient `nu_t` (the paper's `v_t`, >= 0). Default 0.1, the middle of
    /// the 0.05 to 0.15 of Bender et al.'s figures (Ye et al. compare with 0.05 and 0.08).
    pub transfer_coefficient: Real,
    /// The inverse micro-inertia `Theta^-1` (>= 0). Default 0.5 (SPlisHSPlasH).
    pub inverse_microinertia: Real,
    /// The angular viscosity `zeta` (>= 0), which smooths `w` between neighbours. Default 0.1
    /// (SPlisHSPlasH).
    pub angular_viscosity: Real,
    /// Keep Eringen's vortex viscosity `nu_t lap v` in the momentum equation, which makes
    /// the coupling dissipative. Default `false`: Bender et al.'s published form.
    pub vortex_viscosity: bool,
    /// The particle radius (m, > 0) at which the three coefficients are given. Default 0.01,
    /// the radius of the authors' scene files (Bender et al.'s and Ye et al.'s), for which
    /// the defaults and the figures' values were chosen. `null`: the coefficients are used
    /// as given, at every resolution.
    pub reference_particle_radius_m: Option<Real>,
}

/// The coefficients [`MicropolarModel`] applies, at the simulation's particle radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MicropolarCoefficients {
    /// `nu_t` (m^2/s).
    pub transfer_coefficient_m2_s: Real,
    /// `Theta^-1` (1/m^2).
    pub inverse_microinertia_per_m2: Real,
    /// `zeta` (m^2).
    pub angular_viscosity_m2: Real,
}

impl MicropolarCoefficients {
    /// The parameters' coefficients at particle radius `particle_radius_m`: scaled from
    /// `reference_particle_radius_m` like a Froude-similar flow (lengths by
    /// `l = r / r_ref`, times and therefore the step by `sqrt(l)`). `nu_t` is a kinematic
    /// viscosity (`l^1.5`), `Theta^-1` an inverse area (`l^-2`, so that the relaxation rate
    /// `2 Theta^-1 nu_t` scales as an inverse time, `l^-0.5`), and `zeta` an area (`l^2`, so
    /// that the per-step smoothing fraction `Theta^-1 zeta` is the same at every
    /// resolution). Without a reference radius, the parameters as given.
    pub fn scaled(params: &MicropolarParams, particle_radius_m: Real) -> Self {
        let l = params
            .reference_particle_radius_m
            .map_or(1.0, |reference| particle_radius_m / reference);
        Self {
            transfer_coefficient_m2_s: params.transfer_coefficient * l * l.sqrt(),
            inverse_microinertia_per_m2: params.inverse_microinertia / (l * l),
            angular_viscosity_m2: params.angular_viscosity * l * l,
        }
    }
}

impl Default for MicropolarParams {
    fn default() -> Self {
        Self {
            transfer_coefficient: 0.1,
            inverse_microinertia: 0.5,
            angular_viscosity: 0.1,
            vortex_viscosity: false,
            reference_particle_radius_m: Some(0.01),
        }
    }
}

impl MicropolarParams {
    /// Checks every value; errors name `{path}.{field}` and the allowed range.
    pub fn validate(&self, path: &str) -> Result<(), SimError> {
        non_negative(path, "transfer_coefficient", self.transfer_coefficient)?;
        non_negative(path, "inverse_microinertia", self.inverse_microinertia)?;
        non_negative(path, "angular_viscosity", self.angular_viscosity)?;
        match self.reference_particle_radius_m {
            Some(r) if !(r.is_finite() && r > 0.0) => Err(SimError::invalid(
                format!("{path}.reference_particle_radius_m"),
                r,
                "a positive, finite radius (m), or null to use the coefficients as given",
            )),
            _ => Ok(()),
        }
    }
}

/// Micropolar SPH: micro-rotations exchanging angular momentum with the flow.
#[derive(Debug, Default)]
pub struct MicropolarModel {
    params: MicropolarParams,
    /// The coefficients at the simulation's particle radius (set by `init`).
    coefficients: Option<MicropolarCoefficients>,
    field: Option<FieldId>,
    /// `dw/dt` without the angular-viscosity term (1/s^2).
    rate: Vec<Vec3>,
    /// The angular-viscosity increment of `w` over one step (its `1 / dt` cancels) (1/s).
    smoothing: Vec<Vec3>,
    /// The conjugate-gradient buffers of the implicit vortex viscosity.
    diffusion: DiffusionBuffers,
    /// The iterations of the last vortex-viscosity solve.
    diffusion_iterations: usize,
    rate_step: Option<u64>,
}

impl MicropolarModel {
    /// The registry name.
    pub const NAME: &'static str = "micropolar";

    /// The model; fails on parameters out of range.
    pub fn new(params: MicropolarParams) -> Result<Self, SimError> {
        params.validate(Self::NAME)?;
        Ok(Self {
            params,
            ..Self::default()
        })
    }

    /// The parameters.
    pub fn params(&self) -> &MicropolarParams {
        &self.params
    }

    /// The coefficients applied, at the simulation's particle radius (`None` before `init`).
    pub fn coefficients(&self) -> Option<MicropolarCoefficients> {
        self.coefficients
    }

    fn field(&self) -> Result<FieldId, SimError> {
        self.field.ok_or_else(Self::not_initialised)
    }

    fn coefficients_or_err(&self) -> Result<MicropolarCoefficients, SimError> {
        self.coefficients.ok_or_else(Self::not_initialised)
    }

    fn not_initialised() -> SimError {
        SimError::invalid(Self::NAME, "not initialised", "init must run before the first step")
    }
}

impl TurbulenceModel for MicropolarModel {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    /// Registers the micro-rotation `micro_rotation`, zero initially, and scales the
    /// coefficients to the fluid's particle radius.
    fn init(&mut self, ctx: &mut InitContext<'_>) -> Result<(), SimError> {
        self.field = Some(ctx.fluid.register_vector_field(MICRO_ROTATION_FIELD)?);
        self.coefficients = Some(MicropolarCoefficients::scaled(
            &self.params,
            ctx.fluid.particle_radius(),
        ));
        Ok(())
    }

    /// Adds `nu_t curl w` to the accelerations and takes the rates of `w` from `u(n)`.
    fn add_accelerations(&mut self, ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        let field = self.field()?;
        let MicropolarCoefficients {
            transfer_coefficient_m2_s: nu_t,
            inverse_microinertia_per_m2: inv_theta,
            angular_viscosity_m2: zeta,
        } = self.coefficients_or_err()?;
        let fluid = &mut *ctx.fluid;
        let n = fluid.len();
        let (nb, boundary) = (ctx.neighbors, ctx.boundary);
        let m = fluid.particle_mass();
        let rho0 = fluid.rest_density();
        self.rate.resize(n, Vec3::zeros());
        self.smoothing.resize(n, Vec3::zeros());
        let w = fluid.fields.vector(field);
        let (rho, v, x) = (&fluid.densities, &fluid.velocities, &fluid.positions);
        // `V_j = m / rho_j`, cached with the densities.
        let vol = &fluid.volumes;
        // W_ij from the distance: the fluid pair list keeps no kernel values.
        let kernel = ctx.kernel;
        fluid
            .accelerations
            .par_iter_mut()
            .zip(self.rate.par_iter_mut().zip(self.smoothing.par_iter_mut()))
            .enumerate()
            .for_each(|(i, (a, (rate, smooth)))| {
                let wi = w[i];
                let mut curl_w = Vec3::zeros();
                let mut curl_v = Vec3::zeros();
                let mut spread = Vec3::zeros();
                for k in nb.fluid.range(i) {
                    let j = nb.fluid.indices[k] as usize;
                    let g = nb.fluid.gradients[k];
                    let dw = wi - w[j];
                    curl_w += dw.cross(&g) * m;
                    curl_v += (v[i] - v[j]).cross(&g) * m;
                    spread += dw * (vol[j] * kernel.w(&(x[i] - x[j])));
                }
                let mut curl_w_b = Vec3::zeros();
                let mut curl_v_b = Vec3::zeros();
                for k in nb.boundary.range(i) {
                    let b = nb.boundary.indices[k] as usize;
                    let g = nb.boundary.gradients[k];
                    let weight = rho0 * boundary.volumes[b];
                    // A free-slip wall exerts no micropolar traction either.
                    curl_w_b += wi.cross(&g) * (weight * boundary.friction[b]);
                    // A free-slip wall (friction weight 0) creates no vorticity.
                    curl_v_b += (v[i] - boundary.velocities[b]).cross(&g) * (weight * boundary.friction[b]);
                }
                let inv_rho = 1.0 / rho[i];
                *a += (curl_w + curl_w_b) * (nu_t * inv_rho);
                let curl_v = (curl_v + curl_v_b) * inv_rho;
                *rate = (curl_v - wi * 2.0) * (inv_theta * nu_t);
                *smooth = spread * (-inv_theta * zeta);
            });
        self.rate_step = Some(ctx.step);
        Ok(())
    }

    /// `w_i += dt dw_i/dt` for every particle at once, with this step's `dt`; with
    /// `vortex_viscosity`, the implicit vortex-viscosity step of the velocities.
    fn correct_velocities(&mut self, ctx: &mut StepContext<'_>) -> Result<(), SimError> {
        let field = self.field()?;
        let n = ctx.fluid.len();
        if self.rate_step != Some(ctx.step) || self.rate.len() != n {
            return Err(SimError::invalid(
                Self::NAME,
                "micro-rotation update without rates of this step",
                "add_accelerations must run earlier in the same step",
            ));
        }
        let dt = ctx.dt;
        ctx.fluid
            .fields
            .vector_mut(field)
            .par_iter_mut()
            .zip(self.rate.par_iter().zip(self.smoothing.par_iter()))
            .for_each(|(w, (rate, smooth))| *w += rate * dt + smooth);
        if self.params.vortex_viscosity {
            let h = ctx.kernel.support_radius();
            self.diffusion_iterations = implicit_diffusion(
                ctx.fluid,
                ctx.boundary,
                ctx.neighbors,
                h,
                dt * self.coefficients_or_err()?.transfer_coefficient_m2_s,
                &mut self.diffusion,
            );
        }
        Ok(())
    }

    /// `vortex_viscosity_iterations`: the conjugate-gradient iterations of the last
    /// implicit vortex-viscosity solve (0 without `vortex_viscosity`).
    fn counters(&self) -> Vec<(&'static str, f64)> {
        vec![("vortex_viscosity_iterations", self.diffusion_iterations as f64)]
    }
}

/// The reusable buffers of [`implicit_diffusion`]'s conjugate gradients.
#[derive(Clone, Debug, Default)]
struct DiffusionBuffers {
    residual: Vec<Vec3>,
    direction: Vec<Vec3>,
    product: Vec<Vec3>,
    /// `sum_b f_b c_ib` per fluid particle (1/m^2).
    wall_weight: Vec<Real>,
    /// The right-hand side `v* + s sum_b f_b c_ib v_b` (m/s).
    rhs: Vec<Vec3>,
}

/// The symmetric pair weight `c_ij = (V_i + V_j) |x_ij . grad W_ij| / (|x_ij|^2 + 0.01 h^2)`
/// of the scalar SPH Laplacian `L v_i = sum_j c_ij (v_j - v_i)` (Brookshaw 1985, with the
/// volumes averaged so that `c_ij = c_ji`).
#[inline]
fn pair_weight(fluid: &Fluid, nb: &Neighborhood, i: usize, k: usize, regulariser: Real) -> (usize, Real) {
    let j = nb.fluid.indices[k] as usize;
    let xij = fluid.positions[i] - fluid.positions[j];
    let volume = fluid.volumes[i] + fluid.volumes[j];
    let c = volume * xij.dot(&nb.fluid.gradients[k]).abs() / (xij.norm_squared() + regulariser);
    (j, c)
}

/// `out = (1 + s D_wall - s L) p`, `s = dt nu` (m^2).
fn apply(
    fluid: &Fluid,
    nb: &Neighborhood,
    regulariser: Real,
    s: Real,
    wall_weight: &[Real],
    p: &[Vec3],
    out: &mut [Vec3],
) {
    out.par_iter_mut().enumerate().for_each(|(i, o)| {
        let mut lap = Vec3::zeros();
        for k in nb.fluid.range(i) {
            let (j, c) = pair_weight(fluid, nb, i, k, regulariser);
            lap += (p[j] - p[i]) * c;
        }
        *o = p[i] * (1.0 + s * wall_weight[i]) - lap * s;
    });
}

/// `sum_i a_i . b_i` in f64, the same for any thread count.
fn dot(a: &[Vec3], b: &[Vec3]) -> f64 {
    sum_f64(a.len(), |i| a[i].dot(&b[i]) as f64)
}

/// One implicit diffusion step `v <- v + s lap v` of the velocities, `s = dt nu` (m^2):
/// `(1 - s L) v = v*` with `L v_i = sum_j c_ij (v_j - v_i) + sum_b f_b c_ib (v_b - v_i)`, the
/// walls' terms with their velocities `v_b` and friction weights `f_b`
/// (`c_ib = 2 V_b |x_ib . grad W_ib| / (|x_ib|^2 + 0.01 h^2)`), so that a flow moving with its
/// walls (a rigid rotation inside a rotating container) is in `L`'s null space. Solved by
/// conjugate gradients to a relative residual of [`VORTEX_VISCOSITY_TOLERANCE`] (at most
/// [`VORTEX_VISCOSITY_MAX_ITERATIONS`]). The fluid part of `L` is symmetric and negative
/// semi-definite, and the walls add to the diagonal, so the system is symmetric positive
/// definite: with walls at rest the solve cannot raise `sum_i |v_i|^2`, and without walls
/// it conserves momentum. Returns the iterations taken.
fn implicit_diffusion(
    fluid: &mut Fluid,
    boundary: &Boundary,
    nb: &Neighborhood,
    h: Real,
    s: Real,
    buffers: &mut DiffusionBuffers,
) -> usize {
    let n = fluid.len();
    let regulariser = 0.01 * h * h;
    let DiffusionBuffers {
        residual,
        direction,
        product,
        wall_weight,
        rhs,
    } = buffers;
    residual.resize(n, Vec3::zeros());
    direction.resize(n, Vec3::zeros());
    product.resize(n, Vec3::zeros());
    wall_weight.resize(n, 0.0);
    rhs.resize(n, Vec3::zeros());
    let x_f = &fluid.positions;
    wall_weight
        .par_iter_mut()
        .zip(rhs.par_iter_mut())
        .enumerate()
        .for_each(|(i, (d, b))| {
            let (mut weight, mut drive) = (0.0, Vec3::zeros());
            for k in nb.boundary.range(i) {
                let wall = nb.boundary.indices[k] as usize;
                let xib = x_f[i] - boundary.positions[wall];
                let c =
                    2.0 * boundary.volumes[wall] * boundary.friction[wall] * xib.dot(&nb.boundary.gradients[k]).abs()
                        / (xib.norm_squared() + regulariser);
                weight += c;
                drive += boundary.velocities[wall] * c;
            }
            *d = weight;
            *b = fluid.velocities[i] + drive * s;
        });
    // x = v* to start.
    let mut x = std::mem::take(&mut fluid.velocities);
    let b_norm2 = dot(rhs, rhs);
    apply(fluid, nb, regulariser, s, wall_weight, &x, product);
    residual
        .par_iter_mut()
        .zip(rhs.par_iter().zip(product.par_iter()))
        .for_each(|(r, (b, ab))| *r = b - ab);
    direction.copy_from_slice(residual);
    let mut r2 = dot(residual, residual);
    let target = (VORTEX_VISCOSITY_TOLERANCE * VORTEX_VISCOSITY_TOLERANCE) * b_norm2;
    let mut iterations = 0;
    while r2 > target && iterations < VORTEX_VISCOSITY_MAX_ITERATIONS {
        apply(fluid, nb, regulariser, s, wall_weight, direction, product);
        let p_ap = dot(direction, product);
        if p_ap.is_nan() || p_ap <= 0.0 {
            break;
        }
        let alpha = (r2 / p_ap) as Real;
        x.par_iter_mut()
            .zip(direction.par_iter())
            .for_each(|(x, p)| *x += p * alpha);
        residual
            .par_iter_mut()
            .zip(product.par_iter())
            .for_each(|(r, ap)| *r -= ap * alpha);
        let r2_next = dot(residual, residual);
        let beta = (r2_next / r2) as Real;
        direction
            .par_iter_mut()
            .zip(residual.par_iter())
            .for_each(|(p, r)| *p = r + *p * beta);
        r2 = r2_next;
        iterations += 1;
    }
    fluid.velocities = x;
    iterations
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use sph_core::CubicSpline;
    use sph_core::operators::compute_densities;

    /// The implicit vortex viscosity solves its system, conserves momentum and cannot add
    /// energy, however large `dt nu_t / d^2`.
    #[test]
    fn the_implicit_vortex_viscosity_solves_conserves_momentum_and_adds_no_energy() {
        let r: Real = 0.01;
        let d = 2.0 * r;
        let mut f = Fluid::new(r, 1000.0);
        for i in 0..8 {
            for j in 0..8 {
                for k in 0..8 {
                    let t = (i * 64 + j * 8 + k) as Real;
                    let v = Vec3::new((1.3 * t).sin(), (0.7 * t).cos(), (2.9 * t).sin());
                    f.push(Vec3::new(i as Real, j as Real, k as Real) * d, v);
                }
            }
        }
        let kernel = CubicSpline::for_particle_radius(r);
        let mut nb = Neighborhood::new();
        nb.update(&f.positions, &[], &kernel);
        compute_densities(&mut f, &Boundary::new(), &nb, kernel.w_zero());
        let h = kernel.support_radius();
        let energy = |v: &[Vec3]| v.iter().map(|v| v.norm_squared()).sum::<Real>();
        let start = f.velocities.clone();
        let mut buffers = DiffusionBuffers::default();
        let momentum = |v: &[Vec3]| v.iter().fold(Vec3::zeros(), |m, v| m + v);
        for s in [1e-3 * d * d, d * d, 1e3 * d * d] {
            f.velocities.clone_from(&start);
            let iterations = implicit_diffusion(&mut f, &Boundary::new(), &nb, h, s, &mut buffers);
            assert!(iterations < VORTEX_VISCOSITY_MAX_ITERATIONS, "s = {s}: not converged");
            assert!(energy(&f.velocities) < energy(&start), "s = {s}");
            let drift = (momentum(&f.velocities) - momentum(&start)).norm();
            // Against the momentum's scale sum |m v| (the sum of random velocities nearly cancels).
            let scale: Real = start.iter().map(|v| v.norm()).sum();
            assert!(
                drift < 1e-4 * scale,
                "s = {s}: momentum moved by {drift} (scale {scale})"
            );
            // The solve: (1 - s L) v = v*.
            let mut back = vec![Vec3::zeros(); f.len()];
            apply(&f, &nb, 0.01 * h * h, s, &vec![0.0; f.len()], &f.velocities, &mut back);
            let residual = back
                .iter()
                .zip(&start)
                .map(|(a, b)| (a - b).norm_squared())
                .sum::<Real>()
                .sqrt();
            // The recursive residual reaches the tolerance; the true one is bounded by f32's
            // rounding of a system whose diagonal is up to 1 + 6 s / d^2.
            assert!(residual < 2e-3 * energy(&start).sqrt(), "s = {s}: residual {residual}");
            println!(
                "implicit vortex viscosity, s = {:.0e} d^2: {iterations} iterations",
                s / (d * d)
            );
        }
    }

    #[test]
    fn negative_coefficients_are_refused() {
        let err = MicropolarModel::new(MicropolarParams {
            angular_viscosity: -0.1,
            ..Default::default()
        })
        .unwrap_err()
        .to_string();
        assert!(err.contains("micropolar.angular_viscosity"), "{err}");
        MicropolarParams::default().validate("x").unwrap();
        assert!(
            !MicropolarParams::default().vortex_viscosity,
            "the published form is the default"
        );
        for bad in [0.0, -0.01, Real::NAN] {
            let err = MicropolarParams {
                reference_particle_radius_m: Some(bad),
                ..Default::default()
            }
            .validate("micropolar")
            .unwrap_err()
            .to_string();
            assert!(err.contains("micropolar.reference_particle_radius_m"), "{err}");
        }
    }

    #[test]
    fn coefficients_scale_like_a_froude_similar_flow() {
        let params = MicropolarParams::default();
        let at_reference = MicropolarCoefficients::scaled(&params, 0.01);
        assert_relative_eq!(at_reference.transfer_coefficient_m2_s, 0.1, max_relative = 1e-6);
        assert_relative_eq!(at_reference.inverse_microinertia_per_m2, 0.5, max_relative = 1e-6);
        assert_relative_eq!(at_reference.angular_viscosity_m2, 0.1, max_relative = 1e-6);
        // A quarter of the radius: nu_t by 1/8, Theta^-1 by 16, zeta by 1/16.
        let quarter = MicropolarCoefficients::scaled(&params, 0.0025);
        assert_relative_eq!(quarter.transfer_coefficient_m2_s, 0.1 / 8.0, max_relative = 1e-6);
        assert_relative_eq!(quarter.inverse_microinertia_per_m2, 8.0, max_relative = 1e-6);
        assert_relative_eq!(quarter.angular_viscosity_m2, 0.1 / 16.0, max_relative = 1e-6);
        // The relaxation rate is an inverse time (l^-0.5); the per-step smoothing is invariant.
        let rate = |c: &MicropolarCoefficients| 2.0 * c.inverse_microinertia_per_m2 * c.transfer_coefficient_m2_s;
        assert_relative_eq!(rate(&quarter), rate(&at_reference) * 2.0, max_relative = 1e-6);
        let smoothing = |c: &MicropolarCoefficients| c.inverse_microinertia_per_m2 * c.angular_viscosity_m2;
        assert_relative_eq!(smoothing(&quarter), smoothing(&at_reference), max_relative = 1e-6);
        let unscaled = MicropolarCoefficients::scaled(
            &MicropolarParams {
                reference_particle_radius_m: None,
                ..params
            },
            0.0025,
        );
        assert_eq!(unscaled, at_reference);
    }
}
