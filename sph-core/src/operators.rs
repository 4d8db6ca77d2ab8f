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

/// The Frobenius norm of `M_i^-1` up to which [`renormalised_curl`] applies the full
/// correction, `2 sqrt(6)` (about 4.9; no direction is then amplified more than that). The
/// bulk has `sqrt(3)` (`M` about `I`); on a jittered block of fluid over a wall like the
/// unit test's (computed in a review): 2.1 to 3.2 on its free faces, 2.5 to 4.9 on its edges,
/// 3.4 to 6.1 at its corners (2.43 on a flat surface of the regular lattice, whose `M` is
/// about `diag(1, 1, 1/2)`).
pub const RENORMALISATION_FULL_INVERSE_NORM: Real = 4.898_979_5;

/// The norm of `M_i^-1` from which [`renormalised_curl`] keeps the plain curl, twice
/// [`RENORMALISATION_FULL_INVERSE_NORM`]; in between the two curls are blended linearly in
/// the norm, so that the curl changes continuously as a particle's support empties (a hard
/// switch would make `|omega|` jump, and a force normalised by `grad |omega|` follow it).
pub const RENORMALISATION_PLAIN_INVERSE_NORM: Real = 2.0 * RENORMALISATION_FULL_INVERSE_NORM;

/// The curl of the renormalised gradient (Randles and Libersky 1996; Bonet and Lok 1999):
/// `(curl A)_i = axial(G_i M_i^-1)` with `G_i = sum_j V_j (A_j - A_i) (x) grad W_ij` (the sums
/// of [`gradient`]) and the moment matrix `M_i = sum_j V_j (x_j - x_i) (x) grad W_ij`, the
/// discrete identity (`I` for a full, regular support). The boundary terms enter both with
/// the same weights (`(values, positions)`: `V_b` times the tangential weights), so the curl
/// of every linear field, a rigid motion included, is exact wherever `M_i` is inverted, next
/// to walls as in the bulk, whereas the plain [`curl`] reads it times the local identity
/// factor (1.01 to 1.02 in the bulk, up to 10 % off in the first layer at a wall of a
/// disordered flow). Where `M_i` is near singular (sheets, splashes, nearly isolated
/// particles) the correction fades out: full up to [`RENORMALISATION_FULL_INVERSE_NORM`] of
/// `|M_i^-1|`, the plain curl (`M_i = I`) from [`RENORMALISATION_PLAIN_INVERSE_NORM`] or
/// where `M_i` has no inverse, linear in the norm between. Same sign convention as [`curl`]
/// (+curl).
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
        let axial = |g: &Mat3| Vec3::new(g[(2, 1)] - g[(1, 2)], g[(0, 2)] - g[(2, 0)], g[(1, 0)] - g[(0, 1)]);
        let plain = axial(&g);
        *o = match m.try_inverse() {
            Some(inverse) => {
                let norm = inverse.norm();
                let (full, none) = (RENORMALISATION_FULL_INVERSE_NORM, RENORMALISATION_PLAIN_INVERSE_NORM);
                if norm <= full {
                    axial(&(g * inverse))
                } else if norm < none {
                    let s = (none - norm) / (none - full);
                    axial(&(g * inverse)) * s + plain * (1.0 - s)
                } else {
                    plain
                }
            }
            None => plain,
        };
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
        // top (M about diag(1, 1/2, 1) there): the correction is full. (The block's edges and
        // corners, with norms of M^-1 up to about 6, are partly blended with the plain curl.)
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

    /// Fluid at rest over a plate sliding at 1 m/s: the wall terms enter G (and M), so the first
    /// layers read the shear, like the plain curl does and with its sign; over a free-slip
    /// plate (friction weight 0) neither curl reads anything.
    #[test]
    fn renormalised_curl_sees_a_sliding_wall_only_with_friction() {
        use crate::boundary::StaticMotion;
        let (r, d): (Real, Real) = (0.01, 0.02);
        let mut f = Fluid::new(r, 1000.0);
        for a in 0..8 {
            for b in 0..5 {
                for c in 0..8 {
                    f.push(Vec3::new(a as Real, b as Real + 1.0, c as Real) * d, Vec3::zeros());
                }
            }
        }
        let plate: Vec<Vec3> = (-2..10)
            .flat_map(|a| (-2..10).map(move |c| Vec3::new(a as Real, 0.0, c as Real) * d))
            .collect();
        let mut boundary = Boundary::new();
        let volumes = vec![d * d * d; plate.len()];
        boundary.add_body("plate", plate, volumes, Box::new(StaticMotion), 0.0);
        boundary.velocities.fill(Vec3::new(1.0, 0.0, 0.0));
        let kernel = CubicSpline::for_particle_radius(r);
        let mut nb = Neighborhood::new();
        nb.update(&f.positions, &boundary.positions, &kernel);
        compute_densities(&mut f, &boundary, &nb, kernel.w_zero());
        let first_layer: Vec<usize> = (0..f.len())
            .filter(|&i| {
                (f.positions[i].y / d).round() == 1.0
                    && [0, 2]
                        .iter()
                        .all(|&a| (2..=5).contains(&((f.positions[i][a] / d).round() as i32)))
            })
            .collect();
        assert_eq!(first_layer.len(), 16);
        let read = |boundary: &Boundary| {
            let walls = BoundaryField::velocities(boundary);
            let (mut c, mut p) = (vec![Vec3::zeros(); f.len()], vec![Vec3::zeros(); f.len()]);
            renormalised_curl(&f, &nb, &f.velocities, Some((walls, &boundary.positions)), &mut c);
            curl(&f, &nb, &f.velocities, Some(walls), &mut p);
            (c, p)
        };
        let (c, p) = read(&boundary);
        for &i in &first_layer {
            // u = (U, 0, 0) at the wall below: du_x/dy < 0, so curl_z = -du_x/dy > 0.
            assert!(c[i].z > 10.0 && p[i].z > 10.0, "{i}: {:?} / {:?}", c[i], p[i]);
            assert!(c[i].x.abs() + c[i].y.abs() < 1e-3 * c[i].z, "{i}: {:?}", c[i]);
        }
        let n = boundary.len();
        boundary.set_body_friction(0, &vec![0.0; n]).unwrap();
        let (c, p) = read(&boundary);
        assert!(c.iter().chain(&p).all(|w| w.norm() < 1e-4), "free slip");
    }

    /// Where the support is near singular the correction fades out: two particles (`M` of rank
    /// one, no inverse) and a sheet one particle thick with one particle slightly out of its
    /// plane (`M` invertible, its inverse's norm beyond [`RENORMALISATION_PLAIN_INVERSE_NORM`])
    /// read the plain curl, finite. (A few neighbours spread in all directions are not such a
    /// case: their large volumes `m / rho` make `M` about `I` again.)
    #[test]
    fn renormalised_curl_falls_back_where_the_support_is_empty() {
        let r: Real = 0.01;
        let kernel = CubicSpline::for_particle_radius(r);
        let cases: [Vec<Vec3>; 2] = [
            vec![Vec3::zeros(), Vec3::new(0.02, 0.0, 0.0)],
            // A sheet one particle thick, one neighbour 0.4 mm out of its plane.
            vec![
                Vec3::zeros(),
                Vec3::new(0.02, 0.0, 0.0),
                Vec3::new(-0.02, 0.0, 0.0),
                Vec3::new(0.0, 0.02, 0.0),
                Vec3::new(0.0, -0.02, 0.0),
                Vec3::new(0.012, 0.011, 0.0004),
            ],
        ];
        for positions in cases {
            let mut f = Fluid::new(r, 1000.0);
            for (k, p) in positions.iter().enumerate() {
                f.push(
                    *p,
                    Vec3::new((k as Real).sin(), (2.0 * k as Real).cos(), 0.5 * k as Real),
                );
            }
            let mut nb = Neighborhood::new();
            nb.update(&f.positions, &[], &kernel);
            compute_densities(&mut f, &Boundary::new(), &nb, kernel.w_zero());
            // The centre particle's moment matrix, for the record of what the case exercises.
            let mut m = Mat3::zeros();
            for k in nb.fluid.range(0) {
                let j = nb.fluid.indices[k] as usize;
                m += (f.positions[j] - f.positions[0]) * (nb.fluid.gradients[k] * f.volumes[j]).transpose();
            }
            if let Some(inverse) = m.try_inverse() {
                assert!(
                    inverse.norm() >= RENORMALISATION_PLAIN_INVERSE_NORM,
                    "norm {}",
                    inverse.norm()
                );
            }
            let n = f.len();
            let (mut corrected, mut plain) = (vec![Vec3::zeros(); n], vec![Vec3::zeros(); n]);
            renormalised_curl(&f, &nb, &f.velocities, None, &mut corrected);
            curl(&f, &nb, &f.velocities, None, &mut plain);
            assert!(plain[0].norm() > 0.0);
            for i in 0..n {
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
}
