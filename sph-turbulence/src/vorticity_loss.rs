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
//! Two passes over the pairs: the velocity gradients of `u(n)` (with the walls) and of `a`
//! (without), whose antisymmetric parts are the curls, as sph-core's `gradient` and `curl` sum
//! them (the curl in its `+curl` sign convention); then sph-core's Laplacian of `curl(u(n))`.

use sph_core::operators::{BoundaryField, curl, laplacian_at};
use sph_core::{Boundary, CubicSpline, Fluid, Mat3, Neighborhood, Real, StepContext, Vec3};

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
/// smoothing of Eq. (28)), with `curl(u(n))` on their neighbours as well (the Laplacian of
/// Eq. (18) reads it there). Elsewhere the loss, `omega_n` and `omega_next` are zero.
///
/// At MCVSPH's 1 % of samples the loss is read at about a quarter of the particles and
/// `curl(u(n))` needed at nine in ten (an estimate from the sample density, `docs/methods.md`
/// section 10.1); the values at the particles measured are those of the full measurement,
/// bit for bit.
#[derive(Clone, Debug, Default)]
pub struct LossRegion {
    /// 1 where the loss is measured.
    loss: Vec<u8>,
}

impl LossRegion {
    /// The region around the particles whose `flags` exceed 1/2 (one flag per fluid
    /// particle): they and their fluid neighbours carry the loss (`curl(u(n))` is measured
    /// on one more ring, found while the pass walks each particle's neighbours).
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

/// The vorticity-loss pass with reusable buffers (no allocation once they have grown to the
/// particle count).
#[derive(Clone, Debug, Default)]
pub struct VorticityLoss {
    omega_n: Vec<Vec3>,
    /// `omega_next`; between the two passes it holds `(grad u_bar) omega_n`, the stretching
    /// term (1/s^2), formed in pass 1 where both are known (a vector per particle instead of
    /// the 3 x 3 gradient), which pass 2 reads at the same particle before overwriting it.
    omega_next: Vec<Vec3>,
    /// The loss; between the two passes it holds `curl(u_bar)`, which pass 2 reads at the
    /// same particle before overwriting it (three buffers per particle instead of five).
    loss: Vec<Vec3>,
}

impl VorticityLoss {
    /// Empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// The loss at the time of `TurbulenceModel::observe`, when `fluid.velocities` is `u(n)`,
    /// `fluid.accelerations` holds the non-pressure accelerations and `ctx.dt` is this step's.
    pub fn compute(&mut self, ctx: &StepContext<'_>) -> &[Vec3] {
        self.compute_in(ctx, None)
    }

    /// [`compute`](Self::compute) in `region` only (everywhere with `None`); the region
    /// must have been built for this step's neighbour lists.
    pub fn compute_in(&mut self, ctx: &StepContext<'_>, region: Option<&LossRegion>) -> &[Vec3] {
        self.compute_from_in(
            ctx.fluid,
            ctx.boundary,
            ctx.neighbors,
            ctx.kernel,
            &ctx.fluid.velocities,
            &ctx.fluid.accelerations,
            ctx.dt,
            ctx.viscosity_m2_s,
            region,
        )
    }

    /// The loss for explicit velocities `u(n)` (m/s), accelerations `a` (m/s^2), time step
    /// `dt` (s) and kinematic viscosity `nu` (m^2/s); `velocities` and `accelerations` have
    /// one entry per fluid particle.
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
        let n = fluid.len();
        let loss_mask = region.filter(|r| r.loss.len() == n).map(|r| &r.loss[..]);
        let measured = |i: usize| loss_mask.is_none_or(|m| m[i] == 1);
        // curl(u(n)) where the loss is, and where a neighbour's Laplacian reads it.
        let vorticity_needed =
            |i: usize| loss_mask.is_none_or(|m| m[i] == 1 || nb.fluid.neighbors(i).iter().any(|&j| m[j as usize] == 1));
        self.omega_n.resize(n, Vec3::zeros());
        self.omega_next.resize(n, Vec3::zeros());
        self.loss.resize(n, Vec3::zeros());
        let (u, a) = (velocities, accelerations);
        let walls = BoundaryField::velocities(boundary);

        // Pass 1 over the pairs: the velocity gradient of u(n) with the walls and of a without
        // them, as sph-core's `gradient` sums them (`sum_j V_j (A_j - A_i) (x) grad W_ij`, the
        // walls' terms with their tangential weights). The curls are their antisymmetric parts
        // (`curl_at`'s difference form is the same sum: `(A_i - A_j) x g` has the components
        // `G_zy - G_yz`, `G_xz - G_zx`, `G_yx - G_xy` of `G = (A_j - A_i) g^T`), and
        // grad(u_bar) with the walls is `G_u + dt (G_a - a_i (x) sum_b w_b V_b grad W_ib)`: the
        // walls' value of `a` is zero. One pass and two matrices per pair instead of three
        // operators; the same sums up to round-off (`fused_passes_equal_the_separate_operators`).
        let vol = &fluid.volumes;
        self.omega_n
            .par_iter_mut()
            // Pass 1 leaves the stretching term in `omega_next` and curl(u_bar) in `loss`.
            .zip(self.omega_next.par_iter_mut().zip(self.loss.par_iter_mut()))
            .enumerate()
            .for_each(|(i, (omega, (stretch, curl_bar)))| {
                if !vorticity_needed(i) {
                    (*omega, *stretch, *curl_bar) = (Vec3::zeros(), Vec3::zeros(), Vec3::zeros());
                    return;
                }
                let (ui, ai) = (u[i], a[i]);
                let r = nb.fluid.range(i);
                let pairs = nb.fluid.indices[r.clone()].iter().zip(&nb.fluid.gradients[r]);
                if !measured(i) {
                    // Only curl(u(n)), for a neighbour's Laplacian: the six off-diagonal sums
                    // of `G_u` in the same order as below, so the same bits.
                    let (mut zy, mut yz, mut xz, mut zx, mut yx, mut xy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
                    let mut add = |du: Vec3, g: &Vec3| {
                        zy += du.z * g.y;
                        yz += du.y * g.z;
                        xz += du.x * g.z;
                        zx += du.z * g.x;
                        yx += du.y * g.x;
                        xy += du.x * g.y;
                    };
                    for (&j, g) in pairs {
                        let j = j as usize;
                        add((u[j] - ui) * vol[j], g);
                    }
                    for k in nb.boundary.range(i) {
                        let b = nb.boundary.indices[k] as usize;
                        add(
                            (walls.values[b] - ui) * walls.tangential_volume(b),
                            &nb.boundary.gradients[k],
                        );
                    }
                    (*omega, *stretch, *curl_bar) =
                        (Vec3::new(zy - yz, xz - zx, yx - xy), Vec3::zeros(), Vec3::zeros());
                    return;
                }
                let (mut gu, mut ga) = (Mat3::zeros(), Mat3::zeros());
                for (&j, g) in pairs {
                    let j = j as usize;
                    let du = (u[j] - ui) * vol[j];
                    let da = (a[j] - ai) * vol[j];
                    gu += du * g.transpose();
                    ga += da * g.transpose();
                }
                let mut wall_sum = Vec3::zeros();
                for k in nb.boundary.range(i) {
                    let b = nb.boundary.indices[k] as usize;
                    let g = &nb.boundary.gradients[k];
                    let tv = walls.tangential_volume(b);
                    gu += ((walls.values[b] - ui) * tv) * g.transpose();
                    wall_sum += g * tv;
                }
                let w = axial(&gu);
                *omega = w;
                let grad_u_bar: Mat3 = gu + (ga - ai * wall_sum.transpose()) * dt;
                *stretch = grad_u_bar * w;
                *curl_bar = w + axial(&ga) * dt;
            });

        // Pass 2: lap(omega_n) (sph-core's `laplacian_at`), and with it, per particle,
        // omega_next = omega_n + dt ((grad u_bar) omega_n + nu lap omega_n) and the loss
        // omega_next - curl(u_bar).
        let omega = &self.omega_n;
        let h = kernel.support_radius();
        self.omega_next
            .par_iter_mut()
            .zip(self.loss.par_iter_mut())
            .enumerate()
            .for_each(|(i, (next, l))| {
                if !measured(i) {
                    (*next, *l) = (Vec3::zeros(), Vec3::zeros());
                    return;
                }
                let lap = laplacian_at(i, fluid, nb, omega, h);
                // `next` holds the stretching term and `l` curl(u_bar) until overwritten.
                let (stretching, curl_bar) = (*next, *l);
                *next = omega[i] + (stretching + lap * viscosity_m2_s) * dt;
                *l = *next - curl_bar;
            });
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

    /// `omega_n = curl(u(n))` of the last computation (1/s).
    pub fn vorticity(&self) -> &[Vec3] {
        &self.omega_n
    }

    /// `omega_next` of the last computation, the vorticity the velocity should carry at the
    /// end of the step (1/s).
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

    /// The fused passes give the separate operators' values (curl, gradient and Laplacian of
    /// sph-core, combined as Eqs. (18) to (22) say) to round-off, on a field with no symmetry
    /// beside a moving wall.
    #[test]
    fn fused_passes_equal_the_separate_operators() {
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

    /// Measured in a region around a few flagged particles, the loss, `omega_n` and
    /// `omega_next` are those of the full measurement, bit for bit, where the region says
    /// (the loss on the flagged particles and their neighbours, `omega_n` one ring further),
    /// zero elsewhere; the projected re-measurement keeps the loss inside the region only.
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
                assert_eq!((l, p), (Vec3::zeros(), Vec3::zeros()), "{i}");
                if near(i, &in_region) {
                    assert_eq!(w, full.vorticity()[i], "omega_n on the second ring at {i}");
                } else {
                    assert_eq!(w, Vec3::zeros(), "{i}");
                }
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
}
