//! The vorticity loss of Ye et al. (CGF 2024), Alg. 1 and Eqs. (18) to (22), shared by
//! MCVSPH and VRSPH (`docs/methods.md` section 10, step 1):
//!
//! `omega_n = curl(u(n))`, `omega_next = omega_n + dt ((grad u_bar) omega_n + nu lap omega_n)`,
//! `loss = omega_next - curl(u_bar)` with `u_bar = u(n) + dt a` (non-pressure accelerations
//! only). The vorticity equation predicts what the vorticity should become (stretching and
//! viscous diffusion); the loss is what the velocity field fails to carry.
//!
//! Boundary particles enter `curl(u(n))` and the velocity gradient with their velocity `v_b`
//! (and their friction weight: a free-slip wall creates no vorticity) and carry no loss. In
//! `curl(u_bar) = curl(u(n)) + dt curl(a)` the acceleration's curl is the fluid's alone: the
//! walls' terms of the two curls use the same relative velocity and cancel. With the walls'
//! `v_b` in `curl(u_bar)` as well, a uniform acceleration (gravity) left
//! `-dt a x sum_b V_b grad W_ib` in the first layers next to every wall, a loss in still water
//! whose Biot-Savart field drifted the water (`docs/methods.md` section 10.1).
//!
//! One pass over the pairs, where the loss is measured: the velocity gradients of `u(n)`
//! (with the walls) and of `a` (without), whose antisymmetric parts are the curls, as
//! sph-core's `gradient` and `curl` sum them (the curl in its `+curl` sign convention), and
//! sph-core's Laplacian of the vorticity. The Laplacian reads the curl at the neighbours
//! too; in a step that is `fluid.vorticity`, which the simulation measured at the end of the
//! last step on the same pair lists, so no second pass is needed. Under DFSPH that is the curl
//! before the divergence solve, where the paper's `omega_n` is the curl after it: a measured
//! departure from Alg. 1 (`docs/methods.md` section 10.1, "One pass").

use sph_core::operators::{BoundaryField, LAPLACIAN_FACTOR, curl};
use sph_core::{Avx2, Boundary, CubicSpline, Fluid, Mat3, Neighborhood, Real, StepContext, Vec3};

use rayon::prelude::*;

/// The curl held in a velocity gradient `G` (`G_rc = d A_r / d x_c`): `(G_zy - G_yz,
/// G_xz - G_zx, G_yx - G_xy)`.
#[inline(always)]
fn axial(g: &Mat3) -> Vec3 {
    Vec3::new(g[(2, 1)] - g[(1, 2)], g[(0, 2)] - g[(2, 0)], g[(1, 0)] - g[(0, 1)])
}

/// The name of the exported per-particle field holding the loss (1/s).
pub const VORTICITY_LOSS_FIELD: &str = "vorticity_loss";

/// Where [`VorticityLoss`] measures the loss: every fluid particle, or only the particles a
/// Monte Carlo estimator reads, the samples and their fluid neighbours (the support of the
/// smoothing of Eq. (28)). Elsewhere the loss, `omega_n` and `omega_next` are zero.
///
/// At MCVSPH's 1 % of samples the loss is read at about a quarter of the particles (an
/// estimate from the sample density, `docs/methods.md` section 10.1); the values at the
/// particles measured are those of the full measurement, bit for bit.
#[derive(Clone, Debug, Default)]
pub struct LossRegion {
    /// 1 where the loss is measured.
    loss: Vec<u8>,
}

impl LossRegion {
    /// The region around the particles whose `flags` exceed 1/2 (one flag per fluid
    /// particle): they and their fluid neighbours carry the loss.
    pub fn around(&mut self, flags: &[Real], nb: &Neighborhood) {
        self.loss.clear();
        self.loss.resize(flags.len(), 0);
        for (i, _) in flags.iter().enumerate().filter(|(_, f)| **f > 0.5) {
            self.loss[i] = 1;
            for &j in nb.fluid.neighbors(i) {
                self.loss[j as usize] = 1;
            }
        }
    }

    /// The number of particles where the loss is measured.
    pub fn loss_count(&self) -> usize {
        self.loss.iter().filter(|&&m| m == 1).count()
    }
}

/// What the sums over a particle's fluid pairs read.
struct PairInputs<'a> {
    nb: &'a Neighborhood,
    u: &'a [Vec3],
    a: &'a [Vec3],
    x: &'a [Vec3],
    vol: &'a [Real],
    /// The vorticity the Laplacian reads.
    field: &'a [Vec3],
    /// `0.01 h^2` (m^2).
    eps2: Real,
}

/// The sums over one particle's fluid pairs: the two velocity gradients' rows side by side
/// (`rows[r][0..3]` is row `r` of `sum_j V_j (u_j - u_i) (x) grad W_ij`, `rows[r][4..7]` the
/// same of `a`; lanes 3 and 7 are zero) and the Laplacian's sum (without its factor).
struct PairSums {
    rows: [[Real; 8]; 3],
    laplacian: Vec3,
}

impl PairSums {
    fn velocity_gradient(&self) -> Mat3 {
        let r = &self.rows;
        Mat3::new(
            r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
        )
    }

    fn acceleration_gradient(&self) -> Mat3 {
        let r = &self.rows;
        Mat3::new(
            r[0][4], r[0][5], r[0][6], r[1][4], r[1][5], r[1][6], r[2][4], r[2][5], r[2][6],
        )
    }
}

/// [`fluid_pair_sums`] compiled for AVX2 (no fused multiply-add: the portable bits).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(all(target_arch = "x86_64", not(feature = "f64")))]
#[target_feature(enable = "avx2")]
unsafe fn fluid_pair_sums_avx2(i: usize, p: &PairInputs<'_>) -> PairSums {
    fluid_pair_sums(i, p)
}

/// The sums over particle `i`'s fluid pairs, in pair order: per pair both gradients' rows as
/// one eight-lane row each (`dA_r g` for `A = u` and `A = a`, one vector operation of an AVX2
/// build), and sph-core's `laplacian_at` sum of the vorticity field, the same operations in
/// the same order (so the same bits).
#[inline(always)]
fn fluid_pair_sums(i: usize, p: &PairInputs<'_>) -> PairSums {
    let (ui, ai, xi, wi) = (p.u[i], p.a[i], p.x[i], p.field[i]);
    let mut rows = [[0.0 as Real; 8]; 3];
    let mut laplacian = Vec3::zeros();
    let r = p.nb.fluid.range(i);
    for (&j, g) in p.nb.fluid.indices[r.clone()].iter().zip(&p.nb.fluid.gradients[r]) {
        let j = j as usize;
        let vj = p.vol[j];
        let du = (p.u[j] - ui) * vj;
        let da = (p.a[j] - ai) * vj;
        let g8 = [g.x, g.y, g.z, 0.0, g.x, g.y, g.z, 0.0];
        for (row, acc) in rows.iter_mut().enumerate() {
            let d8 = [du[row], du[row], du[row], du[row], da[row], da[row], da[row], da[row]];
            for lane in 0..8 {
                acc[lane] += d8[lane] * g8[lane];
            }
        }
        let xij = xi - p.x[j];
        laplacian += g * (vj * (wi - p.field[j]).dot(&xij) / (xij.norm_squared() + p.eps2));
    }
    PairSums { rows, laplacian }
}

/// The vorticity-loss pass with reusable buffers (no allocation once they have grown to the
/// particle count).
#[derive(Clone, Debug, Default)]
pub struct VorticityLoss {
    /// `curl(u(n))` from the velocity gradient, where the loss is measured.
    omega_n: Vec<Vec3>,
    /// `omega_next`, the vorticity Eq. (18) predicts for the end of the step.
    omega_next: Vec<Vec3>,
    /// The loss.
    loss: Vec<Vec3>,
    /// `curl(u(n))` when the caller gives none ([`compute_from`](Self::compute_from)); empty
    /// in a simulation's step, which reads `fluid.vorticity`.
    curl_scratch: Vec<Vec3>,
    /// Whether `omega_n` and `omega_next` are left unkept ([`Self::loss_only`]).
    loss_only: bool,
}

impl VorticityLoss {
    /// Empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Buffers that keep the loss alone: [`vorticity`](Self::vorticity) and
    /// [`predicted_vorticity`](Self::predicted_vorticity) stay empty, 24 bytes per particle
    /// less. For a reader of the within-step loss, which needs nothing else after the pass
    /// (the projected reading re-measures against `omega_next`, the Lagrangian one carries it
    /// and reads `omega_n`).
    pub fn loss_only() -> Self {
        Self {
            loss_only: true,
            ..Self::default()
        }
    }

    /// The loss at the time of `TurbulenceModel::observe`, when `fluid.velocities` is `u(n)`,
    /// `fluid.accelerations` holds the non-pressure accelerations and `ctx.dt` is this step's.
    /// In a simulation's step the Laplacian of Eq. (18) reads `fluid.vorticity`, the curl the
    /// simulation measured at the end of the last step on this step's pair lists (the same
    /// operator, with the walls; under DFSPH the curl of the velocities before the divergence
    /// solve); see [`compute_in`](Self::compute_in) for when it does.
    pub fn compute(&mut self, ctx: &StepContext<'_>) -> &[Vec3] {
        self.compute_in(ctx, None)
    }

    /// [`compute`](Self::compute) in `region` only (everywhere with `None`); the region
    /// must have been built for this step's neighbour lists. `fluid.vorticity` is read only
    /// when the context carries the step's [`PairSums`](sph_core::PairSums): the simulation
    /// measures them and the curl in one pass
    /// ([`measure_vorticity_and_pair_sums`](sph_core::pair_sums::measure_vorticity_and_pair_sums)),
    /// so then the field is this step's starting curl. A context without them (built by hand,
    /// whose `fluid.vorticity` may be stale or zero), or a field without one entry per fluid
    /// particle, makes the pass measure the curl itself.
    pub fn compute_in(&mut self, ctx: &StepContext<'_>, region: Option<&LossRegion>) -> &[Vec3] {
        let f: &Fluid = ctx.fluid;
        let vorticity = ctx.pair_sums.is_some().then_some(&f.vorticity[..]);
        self.compute_with(
            f,
            ctx.boundary,
            ctx.neighbors,
            ctx.kernel,
            &f.velocities,
            vorticity,
            &f.accelerations,
            ctx.dt,
            ctx.viscosity_m2_s,
            region,
        )
    }

    /// The loss for explicit velocities `u(n)` (m/s), accelerations `a` (m/s^2), time step
    /// `dt` (s) and kinematic viscosity `nu` (m^2/s); `velocities` and `accelerations` have
    /// one entry per fluid particle. The Laplacian reads `curl(velocities)`, measured here.
    pub fn compute_from(
        &mut self,
        fluid: &Fluid,
        boundary: &Boundary,
        nb: &Neighborhood,
        kernel: &CubicSpline,
        velocities: &[Vec3],
        accelerations: &[Vec3],
        dt: Real,
        viscosity_m2_s: Real,
    ) -> &[Vec3] {
        self.compute_from_in(
            fluid,
            boundary,
            nb,
            kernel,
            velocities,
            accelerations,
            dt,
            viscosity_m2_s,
            None,
        )
    }

    /// [`compute_from`](Self::compute_from) in `region` only (everywhere with `None`, or
    /// when the region does not have one entry per fluid particle).
    pub fn compute_from_in(
        &mut self,
        fluid: &Fluid,
        boundary: &Boundary,
        nb: &Neighborhood,
        kernel: &CubicSpline,
        velocities: &[Vec3],
        accelerations: &[Vec3],
        dt: Real,
        viscosity_m2_s: Real,
        region: Option<&LossRegion>,
    ) -> &[Vec3] {
        self.compute_with(
            fluid,
            boundary,
            nb,
            kernel,
            velocities,
            None,
            accelerations,
            dt,
            viscosity_m2_s,
            region,
        )
    }

    /// The one pass over the pairs. `vorticity` is `curl(velocities)` on every fluid
    /// particle, read by the Laplacian; with `None`, or without one entry per fluid particle,
    /// it is measured first (sph-core's `curl`).
    fn compute_with(
        &mut self,
        fluid: &Fluid,
        boundary: &Boundary,
        nb: &Neighborhood,
        kernel: &CubicSpline,
        velocities: &[Vec3],
        vorticity: Option<&[Vec3]>,
        accelerations: &[Vec3],
        dt: Real,
        viscosity_m2_s: Real,
        region: Option<&LossRegion>,
    ) -> &[Vec3] {
        let n = fluid.len();
        let walls = BoundaryField::velocities(boundary);
        let field: &[Vec3] = match vorticity {
            Some(w) if w.len() == n => w,
            _ => {
                self.curl_scratch.resize(n, Vec3::zeros());
                curl(fluid, nb, velocities, Some(walls), &mut self.curl_scratch);
                &self.curl_scratch
            }
        };
        let loss_mask = region.filter(|r| r.loss.len() == n).map(|r| &r.loss[..]);
        let measured = |i: usize| loss_mask.is_none_or(|m| m[i] == 1);
        if self.loss_only {
            // Dropped once, if a caller kept them before.
            self.omega_n = Vec::new();
            self.omega_next = Vec::new();
        } else {
            self.omega_n.resize(n, Vec3::zeros());
            self.omega_next.resize(n, Vec3::zeros());
        }
        self.loss.resize(n, Vec3::zeros());
        let (u, a) = (velocities, accelerations);
        let (x, vol) = (&fluid.positions, &fluid.volumes);
        let eps2 = 0.01 * kernel.support_radius() * kernel.support_radius();
        let pairs = PairInputs {
            nb,
            u,
            a,
            x,
            vol,
            field,
            eps2,
        };
        let avx2 = Avx2::detect();
        #[cfg(not(all(target_arch = "x86_64", not(feature = "f64"))))]
        let _ = avx2;

        // Per pair: the velocity gradient of u(n) with the walls and of a without them, the
        // sums of sph-core's `gradient` (`sum_j V_j (A_j - A_i) (x) grad W_ij`, the walls'
        // terms with their tangential weights; the products in another order, so equal to
        // round-off, not bit for bit), and sph-core's `laplacian_at` of the vorticity field
        // (the same sum in the same order, so the same bits). The curls are
        // the gradients' antisymmetric parts (`curl_at`'s difference form is the same sum:
        // `(A_i - A_j) x g` has the components `G_zy - G_yz`, `G_xz - G_zx`, `G_yx - G_xy` of
        // `G = (A_j - A_i) g^T`), and grad(u_bar) with the walls is
        // `G_u + dt (G_a - a_i (x) sum_b w_b V_b grad W_ib)`: the walls' value of `a` is zero
        // (`fused_pass_equals_the_separate_operators`). Then, per particle,
        // omega_next = omega_n + dt ((grad u_bar) omega_n + nu lap omega) and the loss
        // omega_next - curl(u_bar): returned as (omega_n, omega_next, loss), zero outside the
        // region.
        let at = |i: usize| -> (Vec3, Vec3, Vec3) {
            if !measured(i) {
                return (Vec3::zeros(), Vec3::zeros(), Vec3::zeros());
            }
            let (ui, ai) = (u[i], a[i]);
            let sums = match avx2 {
                #[cfg(all(target_arch = "x86_64", not(feature = "f64")))]
                // SAFETY: an `Avx2` exists only when the CPU reports AVX2
                // (`Avx2::detect`).
                Some(_proof) => unsafe { fluid_pair_sums_avx2(i, &pairs) },
                _ => fluid_pair_sums(i, &pairs),
            };
            let mut gu = sums.velocity_gradient();
            let ga = sums.acceleration_gradient();
            let lap = sums.laplacian;
            let mut wall_sum = Vec3::zeros();
            for k in nb.boundary.range(i) {
                let b = nb.boundary.indices[k] as usize;
                let g = &nb.boundary.gradients[k];
                let tv = walls.tangential_volume(b);
                gu += ((walls.values[b] - ui) * tv) * g.transpose();
                wall_sum += g * tv;
            }
            let w = axial(&gu);
            let grad_u_bar: Mat3 = gu + (ga - ai * wall_sum.transpose()) * dt;
            let stretching = grad_u_bar * w;
            let curl_bar = w + axial(&ga) * dt;
            let next = w + (stretching + lap * LAPLACIAN_FACTOR * viscosity_m2_s) * dt;
            (w, next, next - curl_bar)
        };
        if self.loss_only {
            self.loss.par_iter_mut().enumerate().for_each(|(i, l)| *l = at(i).2);
        } else {
            self.omega_n
                .par_iter_mut()
                .zip(self.omega_next.par_iter_mut().zip(self.loss.par_iter_mut()))
                .enumerate()
                .for_each(|(i, (omega, (next, l)))| (*omega, *next, *l) = at(i));
        }
        &self.loss
    }

    /// The Lagrangian reading ([`LossReading::Lagrangian`](crate::LossReading::Lagrangian)):
    /// replaces the loss by `carried - curl(u(n))`, the vorticity each particle carried from
    /// its previous step minus the curl of the last computation, where `carried_valid` is
    /// positive, and by zero where it is not (a particle on its first step). Both slices have
    /// one entry per fluid particle; the `omega_next` of the last computation is kept (it is
    /// what the particles carry into the next step).
    pub fn read_against_carried(&mut self, carried: &[Vec3], carried_valid: &[Real]) {
        debug_assert_eq!(carried.len(), self.loss.len(), "one carried value per fluid particle");
        if carried.len() != self.loss.len() || carried_valid.len() != self.loss.len() {
            return;
        }
        self.loss
            .par_iter_mut()
            .zip(self.omega_n.par_iter())
            .zip(carried.par_iter().zip(carried_valid.par_iter()))
            .for_each(|((l, w), (c, valid))| *l = if *valid > 0.0 { c - w } else { Vec3::zeros() });
    }

    /// Replaces the loss by `omega_next - curl(velocities)`, keeping the `omega_next` of the
    /// last computation (the loss against a later velocity field, such as the projected one),
    /// in `region` only, which must be the last computation's (everywhere with `None`).
    pub fn remeasure_against(
        &mut self,
        fluid: &Fluid,
        boundary: &Boundary,
        nb: &Neighborhood,
        velocities: &[Vec3],
        region: Option<&LossRegion>,
    ) {
        let n = fluid.len();
        if self.loss.len() != n || self.omega_next.len() != n {
            return;
        }
        // curl(velocities) into the loss buffer, then the loss in place.
        curl(
            fluid,
            nb,
            velocities,
            Some(BoundaryField::velocities(boundary)),
            &mut self.loss,
        );
        let mask = region.filter(|r| r.loss.len() == n).map(|r| &r.loss[..]);
        self.loss
            .par_iter_mut()
            .zip(self.omega_next.par_iter())
            .enumerate()
            .for_each(|(i, (l, next))| {
                // Outside the region of the last computation there is no prediction.
                *l = if mask.is_none_or(|m| m[i] == 1) {
                    next - *l
                } else {
                    Vec3::zeros()
                }
            });
    }

    /// The loss of the last computation (1/s), one value per fluid particle.
    pub fn loss(&self) -> &[Vec3] {
        &self.loss
    }

    /// `omega_n = curl(u(n))` of the last computation (1/s); empty for
    /// [`loss_only`](Self::loss_only) buffers.
    pub fn vorticity(&self) -> &[Vec3] {
        &self.omega_n
    }

    /// `omega_next` of the last computation, the vorticity the velocity should carry at the
    /// end of the step (1/s); empty for [`loss_only`](Self::loss_only) buffers.
    pub fn predicted_vorticity(&self) -> &[Vec3] {
        &self.omega_next
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::operators::compute_densities;

    /// `(sin(f0 i), cos(f1 i), z sin(f2 i))` at particle `i`: a field with no symmetry.
    fn varied_field(n: usize, f: [Real; 3], z: Real) -> Vec<Vec3> {
        (0..n)
            .map(|i| {
                let t = i as Real;
                Vec3::new((f[0] * t).sin(), (f[1] * t).cos(), (f[2] * t).sin() * z)
            })
            .collect()
    }

    fn lattice(n: usize) -> (Fluid, Neighborhood, CubicSpline) {
        let r: Real = 0.01;
        let d = 2.0 * r;
        let mut f = Fluid::new(r, 1000.0);
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    f.push(Vec3::new(i as Real, j as Real, k as Real) * d, Vec3::zeros());
                }
            }
        }
        let kernel = CubicSpline::for_particle_radius(r);
        let mut nb = Neighborhood::new();
        nb.update(&f.positions, &[], &kernel);
        compute_densities(&mut f, &Boundary::new(), &nb, kernel.w_zero());
        (f, nb, kernel)
    }

    #[test]
    fn no_loss_when_the_accelerations_carry_the_predicted_vorticity() {
        // A rigid rotation with zero acceleration: grad u omega = Omega x (2 Omega) = 0 and
        // lap omega = 0 in the interior, so omega_next = omega_n = curl(u_bar): no loss
        // (three layers in from the faces: the surface layer's low density changes the volumes
        // its neighbours see, and the Laplacian reaches one layer further).
        let n = 10;
        let (mut f, nb, kernel) = lattice(n);
        let omega = Vec3::new(0.0, 0.0, 1.5);
        for i in 0..f.len() {
            f.velocities[i] = omega.cross(&f.positions[i]);
        }
        let a = vec![Vec3::zeros(); f.len()];
        let v = f.velocities.clone();
        let mut vl = VorticityLoss::new();
        let loss = vl.compute_from(&f, &Boundary::new(), &nb, &kernel, &v, &a, 1e-3, 0.01);
        let d = f.particle_spacing();
        let interior = |p: &Vec3| (0..3).all(|a| (p[a] / d).round() >= 3.0 && (p[a] / d).round() <= (n - 4) as Real);
        let mut checked = 0;
        for (i, l) in loss.iter().enumerate() {
            if interior(&f.positions[i]) {
                assert!(l.norm() < 1e-4 * omega.norm(), "particle {i}: {l:?}");
                checked += 1;
            }
        }
        assert_eq!(checked, (n - 6).pow(3));
    }

    #[test]
    fn damping_the_velocity_shows_up_as_loss() {
        // a = -u / (2 dt) halves u_bar: the loss is half the vorticity (plus O(dt) terms).
        let (mut f, nb, kernel) = lattice(10);
        let omega = Vec3::new(0.5, 0.0, 1.0);
        for i in 0..f.len() {
            f.velocities[i] = omega.cross(&f.positions[i]);
        }
        let dt: Real = 1e-3;
        let a: Vec<Vec3> = f.velocities.iter().map(|v| -v / (2.0 * dt)).collect();
        let v = f.velocities.clone();
        let mut vl = VorticityLoss::new();
        let loss = vl
            .compute_from(&f, &Boundary::new(), &nb, &kernel, &v, &a, dt, 0.0)
            .to_vec();
        let curl_n = vl.vorticity();
        for i in 0..f.len() {
            let expected = curl_n[i] * 0.5;
            assert!((loss[i] - expected).norm() < 1e-2 * expected.norm().max(1e-3), "{i}");
        }
    }

    /// A plate under a lattice of fluid, with boundary velocities of no symmetry.
    fn over_a_plate(r: Real) -> (Fluid, Boundary, Neighborhood, CubicSpline) {
        use sph_core::StaticMotion;
        let (mut f, _, kernel) = lattice(7);
        let plate: Vec<Vec3> = (-2..9)
            .flat_map(|x| (-2..9).map(move |z| Vec3::new(x as Real, -1.0, z as Real) * (2.0 * r)))
            .collect();
        let mut boundary = Boundary::new();
        let volumes = vec![(2.0 * r).powi(3); plate.len()];
        boundary.add_body("plate", plate, volumes, Box::new(StaticMotion), 0.0);
        let mut nb = Neighborhood::new();
        nb.update(&f.positions, &boundary.positions, &kernel);
        compute_densities(&mut f, &boundary, &nb, kernel.w_zero());
        (f, boundary, nb, kernel)
    }

    /// `curl(u_bar)` is `curl(u(n))` with the walls plus `dt curl(a)` without them, on a field
    /// with no symmetry.
    #[test]
    fn the_walls_terms_of_the_two_curls_cancel() {
        let (f, mut boundary, nb, kernel) = over_a_plate(0.01);
        for (k, vb) in boundary.velocities.iter_mut().enumerate() {
            *vb = Vec3::new(0.3, 0.0, -0.1 * (k % 5) as Real);
        }
        let v = varied_field(f.len(), [0.3, 0.7, 1.1], 0.5);
        let a: Vec<Vec3> = v.iter().map(|u| Vec3::new(u.y, -u.x, 2.0 * u.z)).collect();
        let dt: Real = 2e-3;
        let mut vl = VorticityLoss::new();
        vl.compute_from(&f, &boundary, &nb, &kernel, &v, &a, dt, 0.0);
        let (mut curl_v, mut curl_a) = (vec![Vec3::zeros(); f.len()], vec![Vec3::zeros(); f.len()]);
        curl(&f, &nb, &v, Some(BoundaryField::velocities(&boundary)), &mut curl_v);
        curl(&f, &nb, &a, None, &mut curl_a);
        let scale = curl_v.iter().fold(0.0 as Real, |m, c| m.max(c.norm()));
        assert!(scale > 0.0);
        for i in 0..f.len() {
            let expected = curl_v[i] + curl_a[i] * dt;
            // The loss is omega_next - curl(u_bar).
            let curl_u_bar = vl.omega_next[i] - vl.loss[i];
            assert!(
                (curl_u_bar - expected).norm() <= 1e-5 * scale,
                "particle {i}: {curl_u_bar:?} vs {expected:?}"
            );
        }
    }

    /// The fused pass gives the separate operators' values (curl, gradient and Laplacian of
    /// sph-core, combined as Eqs. (18) to (22) say) to round-off, on a field with no symmetry
    /// beside a moving wall.
    #[test]
    fn fused_pass_equals_the_separate_operators() {
        use sph_core::operators::{gradient, laplacian};
        let (f, mut boundary, nb, kernel) = over_a_plate(0.01);
        for (k, vb) in boundary.velocities.iter_mut().enumerate() {
            *vb = Vec3::new(0.2, 0.05 * (k % 3) as Real, -0.1);
        }
        let v = varied_field(f.len(), [0.9, 0.4, 1.3], 0.7);
        let a: Vec<Vec3> = v.iter().map(|u| Vec3::new(-2.0 * u.z, u.x, 0.5 * u.y) * 3.0).collect();
        let (dt, nu): (Real, Real) = (2e-3, 1e-3);
        let mut vl = VorticityLoss::new();
        let loss = vl.compute_from(&f, &boundary, &nb, &kernel, &v, &a, dt, nu).to_vec();

        let n = f.len();
        let walls = Some(BoundaryField::velocities(&boundary));
        let u_bar: Vec<Vec3> = v.iter().zip(&a).map(|(u, acc)| u + acc * dt).collect();
        let (mut omega, mut curl_a) = (vec![Vec3::zeros(); n], vec![Vec3::zeros(); n]);
        let (mut grad, mut lap) = (vec![Mat3::zeros(); n], vec![Vec3::zeros(); n]);
        curl(&f, &nb, &v, walls, &mut omega);
        curl(&f, &nb, &a, None, &mut curl_a);
        gradient(&f, &nb, &u_bar, walls, &mut grad);
        laplacian(&f, &nb, &omega, kernel.support_radius(), &mut lap);
        let scale = |f: &[Vec3]| f.iter().fold(0.0 as Real, |m, v| m.max(v.norm()));
        let (s_omega, s_loss) = (scale(&omega), scale(&loss));
        let mut nonzero = 0;
        for i in 0..n {
            let next = omega[i] + (grad[i] * omega[i] + lap[i] * nu) * dt;
            let expected = next - (omega[i] + curl_a[i] * dt);
            assert!(
                (vl.vorticity()[i] - omega[i]).norm() <= 1e-5 * s_omega,
                "curl(u(n)) at {i}"
            );
            assert!(
                (vl.predicted_vorticity()[i] - next).norm() <= 1e-5 * s_omega,
                "omega_next at {i}"
            );
            let e = (loss[i] - expected).norm();
            assert!(e <= 1e-4 * s_loss, "loss at {i}: {:?} vs {expected:?}", loss[i]);
            nonzero += usize::from(expected.norm() > 1e-3 * s_loss);
        }
        assert!(
            nonzero > n / 2,
            "the field must exercise the sums: {nonzero} of {n} nonzero"
        );
    }

    /// Buffers that keep the loss alone give the same loss, bit for bit, and hold no
    /// `omega_n` or `omega_next`.
    #[test]
    fn loss_only_buffers_give_the_same_loss() {
        let (f, mut boundary, nb, kernel) = over_a_plate(0.01);
        for (k, vb) in boundary.velocities.iter_mut().enumerate() {
            *vb = Vec3::new(0.1, 0.02 * (k % 5) as Real, 0.0);
        }
        let v = varied_field(f.len(), [0.7, 0.3, 1.1], 0.9);
        let a = varied_field(f.len(), [0.2, 1.3, 0.5], 4.0);
        let mut full = VorticityLoss::new();
        let mut lean = VorticityLoss::loss_only();
        let expected = full
            .compute_from(&f, &boundary, &nb, &kernel, &v, &a, 2e-3, 1e-3)
            .to_vec();
        let got = lean.compute_from(&f, &boundary, &nb, &kernel, &v, &a, 2e-3, 1e-3);
        assert_eq!(expected, got);
        assert!(
            expected.iter().any(|l| l.norm() > 0.0),
            "the field must exercise the loss"
        );
        assert!(lean.vorticity().is_empty() && lean.predicted_vorticity().is_empty());
        assert_eq!(full.vorticity().len(), f.len());
    }

    /// Measured in a region around a few flagged particles (the flagged particles and their
    /// neighbours), the loss, `omega_n` and `omega_next` are those of the full measurement,
    /// bit for bit, there, and zero elsewhere; the projected re-measurement keeps the loss inside the region only.
    #[test]
    fn the_loss_around_flagged_particles_is_the_full_loss_there() {
        let (f, mut boundary, nb, kernel) = over_a_plate(0.01);
        for vb in boundary.velocities.iter_mut() {
            *vb = Vec3::new(0.1, 0.0, -0.05);
        }
        let n = f.len();
        let v = varied_field(n, [0.7, 0.3, 1.1], 0.5);
        let a: Vec<Vec3> = v.iter().map(|u| Vec3::new(u.y, -u.x, 0.3 * u.z) * 2.0).collect();
        let (dt, nu): (Real, Real) = (2e-3, 1e-3);
        let mut full = VorticityLoss::new();
        full.compute_from(&f, &boundary, &nb, &kernel, &v, &a, dt, nu);
        let flags: Vec<Real> = (0..n).map(|i| if i % 97 == 5 { 1.0 } else { 0.0 }).collect();
        let mut region = LossRegion::default();
        region.around(&flags, &nb);
        let in_loss = region.loss_count();
        assert!(0 < in_loss && in_loss < n / 2, "{in_loss} of {n}");
        let mut part = VorticityLoss::new();
        part.compute_from_in(&f, &boundary, &nb, &kernel, &v, &a, dt, nu, Some(&region));
        let near =
            |i: usize, ring: &dyn Fn(usize) -> bool| ring(i) || nb.fluid.neighbors(i).iter().any(|&j| ring(j as usize));
        let flagged = |i: usize| flags[i] > 0.5;
        let in_region = |i: usize| near(i, &flagged);
        for i in 0..n {
            let (l, w, p) = (part.loss()[i], part.vorticity()[i], part.predicted_vorticity()[i]);
            if in_region(i) {
                assert_eq!(
                    (l, w, p),
                    (full.loss()[i], full.vorticity()[i], full.predicted_vorticity()[i]),
                    "{i}"
                );
            } else {
                assert_eq!((l, w, p), (Vec3::zeros(), Vec3::zeros(), Vec3::zeros()), "{i}");
            }
        }
        // Against a later velocity field, in the region only.
        let later: Vec<Vec3> = v.iter().map(|u| u * 0.9).collect();
        full.remeasure_against(&f, &boundary, &nb, &later, None);
        part.remeasure_against(&f, &boundary, &nb, &later, Some(&region));
        for i in 0..n {
            let want = if in_region(i) { full.loss()[i] } else { Vec3::zeros() };
            assert_eq!(part.loss()[i], want, "re-measured at {i}");
        }
    }

    /// Water at rest beside a wall, under a uniform acceleration along it (gravity beside a
    /// tank's side wall; here the plate is horizontal and the acceleration along x), loses no
    /// vorticity. With the walls' `v_b` in `curl(u_bar)` (the earlier reading) the first layers
    /// held `-dt a x sum_b V_b grad W_ib`, of order `dt a / d` = 1 1/s here.
    #[test]
    fn still_water_beside_a_wall_loses_nothing() {
        let (f, boundary, nb, kernel) = over_a_plate(0.01);
        let v = vec![Vec3::zeros(); f.len()];
        let a = vec![Vec3::new(9.81, 0.0, 0.0); f.len()];
        let dt: Real = 2e-3;
        let mut vl = VorticityLoss::new();
        let loss = vl.compute_from(&f, &boundary, &nb, &kernel, &v, &a, dt, 1e-3);
        let worst = loss.iter().fold(0.0 as Real, |m, l| m.max(l.norm()));
        assert!(worst < 1e-6, "largest loss {worst} 1/s");
        // The earlier reading, for scale: the wall term of curl(u_bar) alone.
        let u_bar: Vec<Vec3> = a.iter().map(|g| g * dt).collect();
        let mut with_walls = vec![Vec3::zeros(); f.len()];
        curl(
            &f,
            &nb,
            &u_bar,
            Some(BoundaryField::velocities(&boundary)),
            &mut with_walls,
        );
        let old = with_walls.iter().fold(0.0 as Real, |m, c| m.max(c.norm()));
        eprintln!("still water beside a wall: largest loss {worst:e} 1/s; the removed wall term {old} 1/s");
        assert!(old > 0.1, "the wall term the fix removes: {old} 1/s");
    }

    /// In a step (a context with the step's pair sums) the Laplacian reads `fluid.vorticity`:
    /// the curl the simulation measured gives `compute_from`'s bits (which measures the curl
    /// itself, as it does when the field is missing or the context has no pair sums, so that
    /// a stale field in a hand-built context is not read), and another field changes the
    /// loss by exactly its Laplacian's share.
    #[test]
    fn in_a_step_the_laplacian_reads_the_fluids_vorticity() {
        use sph_core::StepContext;
        use sph_core::operators::laplacian;
        use sph_core::pair_sums::{PairSums, measure_vorticity_and_pair_sums};
        let (mut f, mut boundary, nb, kernel) = over_a_plate(0.01);
        for vb in boundary.velocities.iter_mut() {
            *vb = Vec3::new(0.1, 0.0, -0.05);
        }
        let n = f.len();
        f.velocities = varied_field(n, [0.7, 0.3, 1.1], 0.5);
        f.accelerations = f
            .velocities
            .iter()
            .map(|u| Vec3::new(u.y, -u.x, 0.3 * u.z) * 2.0)
            .collect();
        let (v, a) = (f.velocities.clone(), f.accelerations.clone());
        let (dt, nu): (Real, Real) = (2e-3, 1e-3);
        let mut reference = VorticityLoss::new();
        let want = reference
            .compute_from(&f, &boundary, &nb, &kernel, &v, &a, dt, nu)
            .to_vec();
        let mut measured = Vec::new();
        let mut sums = PairSums::default();
        measure_vorticity_and_pair_sums(&f, &boundary, &nb, &mut measured, &mut sums);
        let run_with = |f: &mut Fluid, field: Vec<Vec3>, in_a_step: bool| {
            f.vorticity = field;
            let ctx = StepContext {
                fluid: f,
                boundary: &boundary,
                neighbors: &nb,
                kernel: &kernel,
                pair_sums: in_a_step.then_some(&sums),
                dt,
                time_s: 0.0,
                step: 0,
                gravity_m_s2: Vec3::zeros(),
                viscosity_m2_s: nu,
            };
            VorticityLoss::new().compute(&ctx).to_vec()
        };
        let run = |f: &mut Fluid, field: Vec<Vec3>| run_with(f, field, true);
        assert_eq!(run(&mut f, measured.clone()), want, "the simulation's curl");
        assert_eq!(run(&mut f, Vec::new()), want, "no field: measured here");
        assert_eq!(
            run_with(&mut f, vec![Vec3::zeros(); n], false),
            want,
            "a hand-built context: its (here zero) field is not read"
        );
        let doubled: Vec<Vec3> = measured.iter().map(|w| w * 2.0).collect();
        let got = run(&mut f, doubled);
        let mut lap = vec![Vec3::zeros(); n];
        laplacian(&f, &nb, &measured, kernel.support_radius(), &mut lap);
        let scale = lap.iter().fold(0.0 as Real, |m, l| m.max(l.norm())) * nu * dt;
        assert!(scale > 0.0);
        for i in 0..n {
            let expected = want[i] + lap[i] * (nu * dt);
            assert!(
                (got[i] - expected).norm() <= 1e-3 * scale,
                "{i}: {:?} vs {expected:?}",
                got[i]
            );
        }
    }

    /// The AVX2 build of the pair sums gives the portable build's bits (no fused
    /// multiply-adds), on a field with no symmetry.
    #[cfg(all(target_arch = "x86_64", not(feature = "f64")))]
    #[test]
    fn the_avx2_pair_sums_equal_the_portable_bits() {
        let Some(_proof) = Avx2::detect() else {
            eprintln!("no AVX2 here (or SPH_DISABLE_SIMD set): nothing to compare");
            return;
        };
        let (f, nb, kernel) = lattice(8);
        let v = varied_field(f.len(), [0.9, 0.4, 1.3], 0.7);
        let a = varied_field(f.len(), [0.2, 1.7, 0.6], 2.0);
        let w = varied_field(f.len(), [1.1, 0.3, 0.8], 1.5);
        let eps2 = 0.01 * kernel.support_radius() * kernel.support_radius();
        let inputs = PairInputs {
            nb: &nb,
            u: &v,
            a: &a,
            x: &f.positions,
            vol: &f.volumes,
            field: &w,
            eps2,
        };
        for i in 0..f.len() {
            let portable = fluid_pair_sums(i, &inputs);
            // SAFETY: `Avx2::detect` answered `Some`, so the CPU supports AVX2.
            let vector = unsafe { fluid_pair_sums_avx2(i, &inputs) };
            assert_eq!(portable.rows, vector.rows, "gradients at {i}");
            assert_eq!(portable.laplacian, vector.laplacian, "Laplacian at {i}");
        }
    }
}
