//! SPH operators on the cached pair lists (docs/methods.md sections 0 and 1).
//!
//! Volumes are `V_j = m / rho_j` from the current densities. Every operator is a pure
//! per-particle pass, parallel and independent of the thread count.

use crate::boundary::Boundary;
use crate::fluid::Fluid;
use crate::neighbors::Neighborhood;
use crate::real::{Mat3, Real, Vec3};
use rayon::prelude::*;

/// Boundary values entering an operator: one value per boundary particle, the Akinci
/// volumes `V_b`, and optional weights of the terms that see the field's tangential part.
#[derive(Clone, Copy, Debug)]
pub struct BoundaryField<'a> {
    /// The field's value at each boundary particle (for velocities: `v_b`).
    pub values: &'a [Vec3],
    /// Akinci volumes `V_b` (m^3).
    pub volumes: &'a [Real],
    /// Weights of the boundary terms of [`curl`] and [`gradient`] (`None`: all 1); not of
    /// [`divergence`], which sees the normal part. For velocities these are the walls' friction
    /// weights ([`Boundary::friction`]): next to a free-slip wall (weight 0) the fluid slides
    /// freely, and the relative velocity `v_i - v_b`, tangential there, is not a shear, so it
    /// must create neither vorticity nor a velocity gradient (`docs/methods.md` section 3).
    pub tangential_weights: Option<&'a [Real]>,
}

impl<'a> BoundaryField<'a> {
    /// The boundary velocities with their volumes and the walls' friction weights.
    pub fn velocities(boundary: &'a Boundary) -> Self {
        Self {
            values: &boundary.velocities,
            volumes: &boundary.volumes,
            tangential_weights: Some(&boundary.friction),
        }
    }

    /// `V_b` times the tangential weight of particle `b` (exactly `V_b` at weight 1).
    #[inline]
    pub fn tangential_volume(&self, b: usize) -> Real {
        match self.tangential_weights {
            Some(w) => self.volumes[b] * w[b],
            None => self.volumes[b],
        }
    }
}

/// Density with Akinci boundaries, Eq. (4):
/// `rho_i = m W(0) + sum_j m W_ij + sum_b rho0 V_b W_ib`. The fluid sum is the one the
/// neighbour search took while caching the kernel values ([`crate::PairList::kernel_sums`]).
pub fn compute_densities(fluid: &mut Fluid, boundary: &Boundary, nb: &Neighborhood, w_zero: Real) {
    let m = fluid.particle_mass();
    let rho0 = fluid.rest_density();
    let volumes = &boundary.volumes;
    fluid.volumes.resize(fluid.densities.len(), 0.0);
    let volumes_out = &mut fluid.volumes;
    fluid
        .densities
        .par_iter_mut()
        .zip(volumes_out.par_iter_mut())
        .enumerate()
        .for_each(|(i, (rho, vol))| {
            let sum_f = nb.fluid.kernel_sums[i];
            let mut sum_b: Real = 0.0;
            let r = nb.boundary.range(i);
            for (&b, &w) in nb.boundary.indices[r.clone()].iter().zip(&nb.boundary.kernel[r]) {
                sum_b += volumes[b as usize] * w;
            }
            *rho = m * (w_zero + sum_f) + rho0 * sum_b;
            *vol = m / *rho;
        });
}

/// Divergence `(div A)_i = -sum_j V_j (A_i - A_j) . grad W_ij` (positive when expanding),
/// plus `-sum_b V_b (A_i - A_b) . grad W_ib` when boundary values are given.
pub fn divergence(
    fluid: &Fluid,
    nb: &Neighborhood,
    field: &[Vec3],
    boundary: Option<BoundaryField<'_>>,
    out: &mut [Real],
) {
    let vol = &fluid.volumes;
    out.par_iter_mut().enumerate().for_each(|(i, o)| {
        let ai = field[i];
        let mut s: Real = 0.0;
        for k in nb.fluid.range(i) {
            let j = nb.fluid.indices[k] as usize;
            s -= vol[j] * (ai - field[j]).dot(&nb.fluid.gradients[k]);
        }
        if let Some(bf) = boundary {
            for k in nb.boundary.range(i) {
                let b = nb.boundary.indices[k] as usize;
                s -= bf.volumes[b] * (ai - bf.values[b]).dot(&nb.boundary.gradients[k]);
            }
        }
        *o = s;
    });
}

/// Curl `(curl A)_i = sum_j V_j (A_i - A_j) x grad W_ij` — the difference form that
/// approximates **+curl A** (docs/methods.md section 0; the negative of Eq. (21) read literally).
/// With boundary values, `+ sum_b V_b (A_i - A_b) x grad W_ib`.
pub fn curl(fluid: &Fluid, nb: &Neighborhood, field: &[Vec3], boundary: Option<BoundaryField<'_>>, out: &mut [Vec3]) {
    let vol = &fluid.volumes;
    out.par_iter_mut().enumerate().for_each(|(i, o)| {
        *o = curl_at(i, vol, nb, field, boundary);
    });
}

/// The curl of [`curl`] at one particle.
#[inline]
pub fn curl_at(
    i: usize,
    volumes: &[Real],
    nb: &Neighborhood,
    field: &[Vec3],
    boundary: Option<BoundaryField<'_>>,
) -> Vec3 {
    let ai = field[i];
    let mut s = Vec3::zeros();
    for k in nb.fluid.range(i) {
        let j = nb.fluid.indices[k] as usize;
        s += (ai - field[j]).cross(&nb.fluid.gradients[k]) * volumes[j];
    }
    if let Some(bf) = boundary {
        for k in nb.boundary.range(i) {
            let b = nb.boundary.indices[k] as usize;
            s += (ai - bf.values[b]).cross(&nb.boundary.gradients[k]) * bf.tangential_volume(b);
        }
    }
    s
}

/// Gradient of a vector field `(grad A)_i = sum_j V_j (A_j - A_i) (x) grad W_ij`; row `r` is
/// the gradient of component `r`, so `(omega . grad) u = (grad u) omega`.
pub fn gradient(
    fluid: &Fluid,
    nb: &Neighborhood,
    field: &[Vec3],
    boundary: Option<BoundaryField<'_>>,
    out: &mut [Mat3],
) {
    let vol = &fluid.volumes;
    out.par_iter_mut().enumerate().for_each(|(i, o)| {
        let ai = field[i];
        let mut s = Mat3::zeros();
        for k in nb.fluid.range(i) {
            let j = nb.fluid.indices[k] as usize;
            s += (field[j] - ai) * nb.fluid.gradients[k].transpose() * vol[j];
        }
        if let Some(bf) = boundary {
            for k in nb.boundary.range(i) {
                let b = nb.boundary.indices[k] as usize;
                s += (bf.values[b] - ai) * nb.boundary.gradients[k].transpose() * bf.tangential_volume(b);
            }
        }
        *o = s;
    });
}

/// The largest Frobenius norm of `M_i^-1` with which [`renormalised_curl`] corrects a
/// particle's gradient, `2 sqrt(6)`: the geometric mean of the norms for a half-filled
/// support (`2 sqrt(3)`, a particle on a flat free surface, whose `M` is about `I / 2`) and
/// a quarter-filled one (`4 sqrt(3)`, an edge of the surface). Flat surfaces are corrected;
/// edges, thin sheets and splashes, where `M` is near singular, keep the plain curl, and no
/// direction is amplified more than about 4.9 times.
pub const RENORMALISATION_MAX_INVERSE_NORM: Real = 4.898_979_5;

/// The curl of the renormalised gradient (Randles and Libersky 1996; Bonet and Lok 1999):
/// `(curl A)_i = axial(G_i M_i^-1)` with `G_i = sum_j V_j (A_j - A_i) (x) grad W_ij` (the sums
/// of [`gradient`]) and the moment matrix `M_i = sum_j V_j (x_j - x_i) (x) grad W_ij`, the
/// discrete identity (`I` for a full, regular support). The boundary terms enter both with
/// the same weights (`(values, positions)`: `V_b` times the tangential weights), so the curl
/// of every linear field, a rigid motion included, is exact wherever `M_i` is inverted, next
/// to walls as in the bulk, whereas the plain [`curl`] reads it times the local identity
/// factor (1.01 to 1.02 in the bulk, up to 10 % off in the first layer at a wall of a
/// disordered flow). Where `M_i` has no inverse or its inverse's norm exceeds
/// [`RENORMALISATION_MAX_INVERSE_NORM`] the plain sums are used (`M_i = I`). Same sign
/// convention as [`curl`] (+curl).
pub fn renormalised_curl(
    fluid: &Fluid,
    nb: &Neighborhood,
    field: &[Vec3],
    boundary: Option<(BoundaryField<'_>, &[Vec3])>,
    out: &mut [Vec3],
) {
    let (vol, x) = (&fluid.volumes, &fluid.positions);
    out.par_iter_mut().enumerate().for_each(|(i, o)| {
        let (xi, ai) = (x[i], field[i]);
        let (mut g, mut m) = (Mat3::zeros(), Mat3::zeros());
        let r = nb.fluid.range(i);
        for (&j, w) in nb.fluid.indices[r.clone()].iter().zip(&nb.fluid.gradients[r]) {
            let j = j as usize;
            let wt = (w * vol[j]).transpose();
            g += (field[j] - ai) * wt;
            m += (x[j] - xi) * wt;
        }
        if let Some((bf, positions)) = boundary {
            let r = nb.boundary.range(i);
            for (&b, w) in nb.boundary.indices[r.clone()].iter().zip(&nb.boundary.gradients[r]) {
                let b = b as usize;
                let wt = (w * bf.tangential_volume(b)).transpose();
                g += (bf.values[b] - ai) * wt;
                m += (positions[b] - xi) * wt;
            }
        }
        if let Some(inverse) = m.try_inverse()
            && inverse.norm() <= RENORMALISATION_MAX_INVERSE_NORM
        {
            g *= inverse;
        }
        *o = Vec3::new(g[(2, 1)] - g[(1, 2)], g[(0, 2)] - g[(2, 0)], g[(1, 0)] - g[(0, 1)]);
    });
}

/// The Laplacian of Eq. (8):
/// `(lap A)_i = 2 (D + 2) sum_j V_j (A_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) grad W_ij`, D = 3.
///
/// Its continuum limit is `lap A + 2 grad(div A)` (Monaghan 2005), the viscous Laplacian for
/// divergence-free fields. On a cubic lattice at spacing d (26 neighbours) an isotropic
/// quadratic field reads its constant within 1 %, while an anisotropic divergence-free one
/// reads up to 30 % low (the lattice's fourth moments are not isotropic), and the `0.01 h^2`
/// regularisation keeps a few percent of bias under refinement.
pub fn laplacian(fluid: &Fluid, nb: &Neighborhood, field: &[Vec3], support_radius_m: Real, out: &mut [Vec3]) {
    out.par_iter_mut().enumerate().for_each(|(i, o)| {
        *o = laplacian_at(i, fluid, nb, field, support_radius_m);
    });
}

/// The Laplacian of [`laplacian`] at one particle.
#[inline]
pub fn laplacian_at(i: usize, fluid: &Fluid, nb: &Neighborhood, field: &[Vec3], support_radius_m: Real) -> Vec3 {
    let vol = &fluid.volumes;
    let x = &fluid.positions;
    let eps2 = 0.01 * support_radius_m * support_radius_m;
    let (xi, ai) = (x[i], field[i]);
    let mut s = Vec3::zeros();
    let r = nb.fluid.range(i);
    for (&j, g) in nb.fluid.indices[r.clone()].iter().zip(&nb.fluid.gradients[r]) {
        let j = j as usize;
        let xij = xi - x[j];
        let aij = ai - field[j];
        s += g * (vol[j] * aij.dot(&xij) / (xij.norm_squared() + eps2));
    }
    s * LAPLACIAN_FACTOR
}

/// `2 (D + 2)` with D = 3, the factor of Eq. (8).
pub const LAPLACIAN_FACTOR: Real = 10.0;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::CubicSpline;

    /// A cubic lattice of `n^3` particles at spacing `d = 2r` (r = 0.01 m).
    fn lattice(n: usize) -> (Fluid, Neighborhood, CubicSpline) {
        lattice_spaced(n, 1.0)
    }

    /// A cubic lattice of `n^3` particles at spacing `spacing_in_d * d`.
    fn lattice_spaced(n: usize, spacing_in_d: Real) -> (Fluid, Neighborhood, CubicSpline) {
        let r: Real = 0.01;
        let d = 2.0 * r * spacing_in_d;
        let mut f = Fluid::new(r, 1000.0);
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    f.push(Vec3::new(i as Real * d, j as Real * d, k as Real * d), Vec3::zeros());
                }
            }
        }
        let kernel = CubicSpline::for_particle_radius(r);
        let mut nb = Neighborhood::new();
        nb.update(&f.positions, &[], &kernel);
        compute_densities(&mut f, &Boundary::new(), &nb, kernel.w_zero());
        (f, nb, kernel)
    }

    /// Particles at least `margin` spacings from every face of an `n^3` lattice.
    fn interior(f: &Fluid, n: usize, margin: usize) -> Vec<usize> {
        interior_spaced(f, n, margin, 1.0)
    }

    fn interior_spaced(f: &Fluid, n: usize, margin: usize, spacing_in_d: Real) -> Vec<usize> {
        let d = f.particle_spacing() * spacing_in_d;
        (0..f.len())
            .filter(|&i| {
                let p = f.positions[i] / d;
                (0..3).all(|a| p[a].round() as usize >= margin && (p[a].round() as usize) < n - margin)
            })
            .collect()
    }

    #[test]
    fn fresh_lattice_reads_080_rest_density() {
        let (f, _, _) = lattice(10);
        for i in interior(&f, 10, 2) {
            assert!((f.densities[i] / 1000.0 - 0.80).abs() < 0.01, "rho {}", f.densities[i]);
        }
    }

    /// `sum_j V_j (x_j - x_i)_x (grad W_ij)_x`: the lattice's discrete identity factor.
    fn lattice_factor(f: &Fluid, nb: &Neighborhood, i: usize) -> Real {
        nb.fluid
            .range(i)
            .map(|k| {
                let j = nb.fluid.indices[k] as usize;
                f.volume(j) * (f.positions[j] - f.positions[i]).x * nb.fluid.gradients[k].x
            })
            .sum()
    }

    #[test]
    fn curl_of_rigid_rotation_is_plus_two_omega() {
        let (mut f, nb, _) = lattice(10);
        let omega = Vec3::new(0.3, -1.2, 2.0);
        for i in 0..f.len() {
            f.velocities[i] = omega.cross(&f.positions[i]);
        }
        let mut out = vec![Vec3::zeros(); f.len()];
        curl(&f, &nb, &f.velocities, None, &mut out);
        for i in interior(&f, 10, 2) {
            let factor = lattice_factor(&f, &nb, i);
            let c = out[i];
            // Parallel to +Omega (the sign convention), magnitude 2 |Omega| times the factor.
            assert!(c.dot(&omega) > 0.0);
            assert!(
                (c - omega * 2.0 * factor).norm() < 1e-3 * omega.norm(),
                "curl {c:?}, factor {factor}"
            );
            assert!((factor - 1.0).abs() < 0.05, "factor {factor}");
        }
    }

    /// The settled lattice: spacing `0.8^(1/3) d`, which reads rho0 (docs/methods.md section 0).
    /// On the fresh lattice (spacing d, 26 neighbours) the discrete identity factor is 1.020,
    /// on this one 1.010.
    const SETTLED: Real = 0.928_317_8;

    #[test]
    fn settled_lattice_reads_rest_density() {
        let (f, _, _) = lattice_spaced(10, SETTLED);
        for i in interior_spaced(&f, 10, 3, SETTLED) {
            assert!((f.densities[i] / 1000.0 - 1.0).abs() < 0.01, "rho {}", f.densities[i]);
        }
    }

    #[test]
    fn gradient_of_linear_field_is_its_matrix() {
        let (f, nb, _) = lattice_spaced(10, SETTLED);
        let m = Mat3::new(1.0, -2.0, 0.5, 0.3, 0.7, -1.1, 2.0, 0.0, -0.4);
        let field: Vec<Vec3> = f.positions.iter().map(|x| m * x + Vec3::new(1.0, 2.0, 3.0)).collect();
        let mut out = vec![Mat3::zeros(); f.len()];
        gradient(&f, &nb, &field, None, &mut out);
        for i in interior_spaced(&f, 10, 3, SETTLED) {
            let err = (out[i] - m).norm() / m.norm();
            assert!(err < 0.02, "relative error {err}");
        }
    }

    #[test]
    fn divergence_of_linear_field_is_its_trace() {
        let (f, nb, _) = lattice_spaced(10, SETTLED);
        let field: Vec<Vec3> = f
            .positions
            .iter()
            .map(|x| Vec3::new(2.0 * x.x, -0.5 * x.y, 0.25 * x.z))
            .collect();
        let mut out = vec![0.0; f.len()];
        divergence(&f, &nb, &field, None, &mut out);
        for i in interior_spaced(&f, 10, 3, SETTLED) {
            assert!((out[i] - 1.75).abs() < 0.02 * 1.75, "div {}", out[i]);
        }
    }

    /// `A = |x|^2 c`: lap A = 6 c, div A = 2 c . x, so `lap A + 2 grad(div A) = 10 c`.
    fn isotropic_quadratic(p: &Vec3) -> Vec3 {
        Vec3::new(1.0, -2.0, 0.5) * p.norm_squared()
    }

    #[test]
    fn laplacian_of_quadratic_field_is_its_constant() {
        // Eq. (8) tends to lap A + 2 grad(div A) (Monaghan 2005), which is the viscous
        // Laplacian lap A for divergence-free A. On the fluid's own lattice (spacing d) the
        // isotropic quadratic field reads its constant 10 c within 1 %.
        let (f, nb, kernel) = lattice(12);
        let field: Vec<Vec3> = f.positions.iter().map(isotropic_quadratic).collect();
        let mut out = vec![Vec3::zeros(); f.len()];
        laplacian(&f, &nb, &field, kernel.support_radius(), &mut out);
        let expected = Vec3::new(1.0, -2.0, 0.5) * 10.0;
        for i in interior(&f, 12, 2) {
            let err = (out[i] - expected).norm() / expected.norm();
            assert!(err < 0.05, "lap {:?}, relative error {err}", out[i]);
        }
    }

    /// A jittered block of fluid over a plate that moves with the field: the renormalised
    /// curl of a rigid rotation is exact at every particle, the first layers over the plate
    /// and the block's faces included; the plain curl is not.
    #[test]
    fn renormalised_curl_of_rigid_rotation_is_exact_next_to_a_wall() {
        use crate::boundary::StaticMotion;
        use rand::{RngExt, SeedableRng};
        let (r, d): (Real, Real) = (0.01, 0.02);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut f = Fluid::new(r, 1000.0);
        for a in 0..8 {
            for b in 0..6 {
                for c in 0..8 {
                    let jitter = Vec3::new(rng.random(), rng.random(), rng.random()) * (0.3 * d);
                    f.push(
                        Vec3::new(a as Real, b as Real + 1.0, c as Real) * d + jitter,
                        Vec3::zeros(),
                    );
                }
            }
        }
        let plate: Vec<Vec3> = (-2..10)
            .flat_map(|a| {
                (-2..10).flat_map(move |c| (0..2).map(move |l| Vec3::new(a as Real, -(l as Real), c as Real) * d))
            })
            .collect();
        let mut boundary = Boundary::new();
        let volumes = vec![d * d * d; plate.len()];
        boundary.add_body("plate", plate, volumes, Box::new(StaticMotion), 0.0);
        let omega = Vec3::new(0.4, -1.5, 2.5);
        let centre = Vec3::new(0.07, 0.05, 0.09);
        for i in 0..f.len() {
            f.velocities[i] = omega.cross(&(f.positions[i] - centre));
        }
        for b in 0..boundary.len() {
            boundary.velocities[b] = omega.cross(&(boundary.positions[b] - centre));
        }
        let kernel = CubicSpline::for_particle_radius(r);
        let mut nb = Neighborhood::new();
        nb.update(&f.positions, &boundary.positions, &kernel);
        compute_densities(&mut f, &boundary, &nb, kernel.w_zero());
        let walls = BoundaryField::velocities(&boundary);
        let (mut corrected, mut plain) = (vec![Vec3::zeros(); f.len()], vec![Vec3::zeros(); f.len()]);
        renormalised_curl(
            &f,
            &nb,
            &f.velocities,
            Some((walls, &boundary.positions)),
            &mut corrected,
        );
        curl(&f, &nb, &f.velocities, Some(walls), &mut plain);
        let exact = omega * 2.0;
        // Two columns in from the block's side faces, every layer from the plate to the free
        // top (a half-filled support, M about I / 2): the edges and corners of the block,
        // whose supports are a quarter or an eighth filled, keep the plain curl.
        let columns: Vec<usize> = (0..f.len())
            .filter(|&i| {
                [0, 2]
                    .iter()
                    .all(|&a| (2..=5).contains(&((f.positions[i][a] / d).round() as i32)))
            })
            .collect();
        assert_eq!(columns.len(), 16 * 6);
        let worst = |c: &[Vec3]| {
            columns
                .iter()
                .fold(0.0 as Real, |m, &i| m.max((c[i] - exact).norm() / exact.norm()))
        };
        assert!(worst(&corrected) < 1e-4, "renormalised: {}", worst(&corrected));
        assert!(worst(&plain) > 0.1, "plain: {}", worst(&plain));
    }

    /// Two isolated particles have a rank-one moment matrix: the plain sums are used, finite.
    #[test]
    fn renormalised_curl_falls_back_where_the_support_is_empty() {
        let r: Real = 0.01;
        let mut f = Fluid::new(r, 1000.0);
        f.push(Vec3::zeros(), Vec3::new(0.0, 1.0, 0.0));
        f.push(Vec3::new(0.02, 0.0, 0.0), Vec3::new(0.0, -1.0, 0.0));
        let kernel = CubicSpline::for_particle_radius(r);
        let mut nb = Neighborhood::new();
        nb.update(&f.positions, &[], &kernel);
        compute_densities(&mut f, &Boundary::new(), &nb, kernel.w_zero());
        let (mut corrected, mut plain) = (vec![Vec3::zeros(); 2], vec![Vec3::zeros(); 2]);
        renormalised_curl(&f, &nb, &f.velocities, None, &mut corrected);
        curl(&f, &nb, &f.velocities, None, &mut plain);
        for i in 0..2 {
            assert!(corrected[i].iter().all(|c| c.is_finite()));
            assert!(
                (corrected[i] - plain[i]).norm() <= 1e-6 * plain[i].norm(),
                "{i}: {:?} vs {:?}",
                corrected[i],
                plain[i]
            );
        }
    }
}
