//! Per-particle sums over the pair lists that the start of a step needs, gathered in the
//! pass that measures the vorticity diagnostic.
//!
//! The step ends by rebuilding the pair lists and measuring `curl v` (the
//! `vorticity_mean` of `docs/architecture.md` section 8); the next step begins with the pressure solver's preparation, which
//! reads the same lists and the same velocities (DFSPH's factors and divergence source,
//! Bender and Koschier 2017, Eq. 11 and Algorithm 2). The pair lists are the step's largest
//! memory stream, so [`measure_vorticity_and_pair_sums`] reads them once for both and keeps
//! the solver-independent sums here; a solver turns them into its own quantities per particle.
//!
//! The sums describe the state the step starts from. Code that changes positions or
//! velocities between steps must call [`crate::Simulation::refresh`], as it must for the pair
//! lists and densities.

use crate::boundary::Boundary;
use crate::fluid::Fluid;
use crate::neighbors::Neighborhood;
use crate::real::{Real, Vec3};
use rayon::prelude::*;

/// Sums over each fluid particle's pairs, with the velocities `v` and boundary velocities
/// `v_b` of the state they were measured in, and the fluid's rest volume `V0`.
#[derive(Clone, Debug, Default)]
pub struct PairSums {
    /// `S_i = V0 sum_j grad W_ij + sum_b V_b grad W_ib` over the fluid and boundary
    /// neighbours (1/m): the volume-weighted kernel gradient sum, which DFSPH's factor
    /// (Bender and Koschier 2017, Eq. 11) and IISPH's `d_ii` (Ihmsen et al. 2014) square.
    pub volume_gradient: Vec<Vec3>,
    /// `sum_j |grad W_ij|^2` over fluid neighbours (1/m^8).
    pub gradient_squared: Vec<Real>,
    /// `D_i = V0 sum_j (v_i - v_j) . grad W_ij + sum_b V_b (v_i - v_b) . grad W_ib` (1/s):
    /// the density rate `d(rho_i / rho0)/dt` of the velocities, fluid and boundary parts.
    pub density_rate: Vec<Real>,
}

impl PairSums {
    /// The number of particles the sums are for.
    pub fn len(&self) -> usize {
        self.volume_gradient.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.volume_gradient.is_empty()
    }

    fn resize(&mut self, n: usize) {
        self.volume_gradient.resize(n, Vec3::zeros());
        self.gradient_squared.resize(n, 0.0);
        self.density_rate.resize(n, 0.0);
    }
}

/// `vorticity = curl v` of the fluid's velocities ([`crate::operators::curl`] with the
/// boundary velocities and their friction weights, the same sums in the same order, so the
/// same bits) and, in the same
/// pass over the pairs, their [`PairSums`]. The simulation passes `fluid.vorticity` (taken out
/// of the fluid for the call); a solver that needs the sums on its own passes a scratch buffer.
pub fn measure_vorticity_and_pair_sums(
    fluid: &Fluid,
    boundary: &Boundary,
    nb: &Neighborhood,
    vorticity: &mut Vec<Vec3>,
    sums: &mut PairSums,
) {
    let n = fluid.len();
    sums.resize(n);
    vorticity.resize(n, Vec3::zeros());
    let (v, vol) = (&fluid.velocities, &fluid.volumes);
    let v0 = fluid.rest_volume();
    let (vb, volb) = (&boundary.velocities, &boundary.volumes);
    let walls = crate::operators::BoundaryField::velocities(boundary);
    let PairSums {
        volume_gradient,
        gradient_squared,
        density_rate,
    } = sums;
    vorticity
        .par_iter_mut()
        .zip(volume_gradient.par_iter_mut())
        .zip(gradient_squared.par_iter_mut())
        .zip(density_rate.par_iter_mut())
        .enumerate()
        .for_each(|(i, (((curl, s_i), g_sq), rate))| {
            let vi = v[i];
            let mut c = Vec3::zeros();
            let mut gs = Vec3::zeros();
            let mut sq: Real = 0.0;
            let mut d: Real = 0.0;
            let r = nb.fluid.range(i);
            for (&j, g) in nb.fluid.indices[r.clone()].iter().zip(&nb.fluid.gradients[r]) {
                let j = j as usize;
                let diff = vi - v[j];
                c += diff.cross(g) * vol[j];
                gs += g;
                sq += g.norm_squared();
                d += diff.dot(g);
            }
            let mut bs = Vec3::zeros();
            let mut db: Real = 0.0;
            let r = nb.boundary.range(i);
            for (&b, g) in nb.boundary.indices[r.clone()].iter().zip(&nb.boundary.gradients[r]) {
                let b = b as usize;
                let diff = vi - vb[b];
                // Free-slip walls create no vorticity (the curl's tangential weights).
                c += diff.cross(g) * walls.tangential_volume(b);
                bs += g * volb[b];
                db += volb[b] * diff.dot(g);
            }
            *curl = c;
            *s_i = gs * v0 + bs;
            *g_sq = sq;
            *rate = v0 * d + db;
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::StaticMotion;
    use crate::kernel::CubicSpline;
    use crate::operators::{BoundaryField, compute_densities, curl};
    use rand::{RngExt, SeedableRng};

    /// A block of jittered fluid over a boundary plate, with random velocities.
    fn state() -> (Fluid, Boundary, Neighborhood) {
        let d: Real = 0.01;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let mut positions = Vec::new();
        for x in 0..8 {
            for y in 0..6 {
                for z in 0..7 {
                    let jitter = Vec3::new(rng.random(), rng.random(), rng.random()) * (0.2 * d);
                    positions.push(Vec3::new(x as Real, y as Real + 1.0, z as Real) * d + jitter);
                }
            }
        }
        let mut fluid = Fluid::new(0.5 * d, 1000.0);
        for p in &positions {
            fluid.push(*p, Vec3::new(rng.random(), rng.random(), rng.random()));
        }
        let mut plate = Vec::new();
        for x in -2..10 {
            for z in -2..9 {
                plate.push(Vec3::new(x as Real, 0.0, z as Real) * d);
            }
        }
        let kernel = CubicSpline::new(2.0 * d);
        let volumes = vec![d * d * d; plate.len()];
        let mut boundary = Boundary::new();
        boundary.add_body("plate", plate, volumes, Box::new(StaticMotion), 0.0);
        for (k, vb) in boundary.velocities.iter_mut().enumerate() {
            *vb = Vec3::new(0.1 * k as Real, 0.0, -0.05);
        }
        let mut nb = Neighborhood::new();
        nb.update(&fluid.positions, &boundary.positions, &kernel);
        compute_densities(&mut fluid, &boundary, &nb, kernel.w_zero());
        (fluid, boundary, nb)
    }

    /// Fluid sliding uniformly at 1 m/s along a plate at rest: against a wall with friction
    /// the relative velocity is a shear and the first layers read a vorticity; against a
    /// free-slip wall it is not, and the vorticity is the fluid's own, zero for a uniform flow.
    #[test]
    fn a_free_slip_wall_creates_no_vorticity() {
        let (mut fluid, mut boundary, nb) = state();
        for v in fluid.velocities.iter_mut() {
            *v = Vec3::new(1.0, 0.0, 0.0);
        }
        boundary.velocities.fill(Vec3::zeros());
        let measure = |boundary: &Boundary| {
            let (mut vorticity, mut sums) = (Vec::new(), PairSums::default());
            measure_vorticity_and_pair_sums(&fluid, boundary, &nb, &mut vorticity, &mut sums);
            vorticity.iter().map(|w| w.norm()).fold(0.0, Real::max)
        };
        let with_friction = measure(&boundary);
        assert!(
            with_friction > 10.0,
            "a no-slip plate under 1 m/s of sliding: {with_friction} 1/s"
        );
        let n = boundary.len();
        boundary.set_body_friction(0, &vec![0.0; n]).unwrap();
        assert!(measure(&boundary) < 1e-3, "free slip: {}", measure(&boundary));
    }

    #[test]
    fn vorticity_is_the_curl_bit_for_bit_and_the_sums_are_the_lists_sums() {
        let (fluid, boundary, nb) = state();
        let mut expected = vec![Vec3::zeros(); fluid.len()];
        curl(
            &fluid,
            &nb,
            &fluid.velocities,
            Some(BoundaryField::velocities(&boundary)),
            &mut expected,
        );
        let mut sums = PairSums::default();
        let mut vorticity = Vec::new();
        measure_vorticity_and_pair_sums(&fluid, &boundary, &nb, &mut vorticity, &mut sums);
        assert_eq!(vorticity, expected);
        assert_eq!(sums.len(), fluid.len());
        let v = &fluid.velocities;
        let mut walls_seen = 0;
        for i in 0..fluid.len() {
            let (mut g, mut sq, mut d) = (Vec3::zeros(), 0.0 as Real, 0.0 as Real);
            for k in nb.fluid.range(i) {
                let j = nb.fluid.indices[k] as usize;
                let grad = nb.fluid.gradients[k];
                g += grad;
                sq += grad.dot(&grad);
                d += (v[i] - v[j]).dot(&grad);
            }
            let (mut bg, mut bd) = (Vec3::zeros(), 0.0 as Real);
            for k in nb.boundary.range(i) {
                let b = nb.boundary.indices[k] as usize;
                let grad = nb.boundary.gradients[k];
                bg += grad * boundary.volumes[b];
                bd += boundary.volumes[b] * (v[i] - boundary.velocities[b]).dot(&grad);
            }
            let v0 = fluid.rest_volume();
            let (s_i, rate) = (g * v0 + bg, v0 * d + bd);
            let close = |a: Real, b: Real, scale: Real| (a - b).abs() <= 1e-5 * scale.max(Real::MIN_POSITIVE);
            assert!(
                (sums.volume_gradient[i] - s_i).norm() <= 1e-5 * (v0 * sq.sqrt() + bg.norm()),
                "particle {i}"
            );
            assert!(close(sums.gradient_squared[i], sq, sq), "particle {i}");
            assert!(
                close(sums.density_rate[i], rate, v0 * sq.sqrt() + bg.norm()),
                "particle {i}"
            );
            walls_seen += usize::from(bg.norm() > 0.0);
        }
        // The plate is under the bottom layer only: some particles see it, the top ones do not.
        assert!(
            walls_seen > 0 && walls_seen < fluid.len(),
            "{walls_seen} of {}",
            fluid.len()
        );
    }
}
