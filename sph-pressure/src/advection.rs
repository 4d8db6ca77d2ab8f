//! The rate of change of the summation density along a velocity field, shared by the
//! implicit solvers: IISPH's and DFSPH's advected density `rho_adv` (docs/methods.md sections 5
//! and 6) and DFSPH's divergence source.

use sph_core::reduce::pair_sum;
use sph_core::{Boundary, Neighborhood, Real, Vec3};

/// The velocities and volumes the density rate is taken over.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DensityRate<'a> {
    /// Pair lists with cached gradients.
    pub neighbors: &'a Neighborhood,
    /// Fluid velocities (m/s).
    pub velocities: &'a [Vec3],
    /// Boundary velocities `v_b` (m/s).
    pub boundary_velocities: &'a [Vec3],
    /// Akinci volumes `V_b` (m^3).
    pub boundary_volumes: &'a [Real],
    /// The fluid's rest volume `V0 = m / rho0` (m^3).
    pub rest_volume: Real,
}

impl<'a> DensityRate<'a> {
    /// The rate over `velocities` with the boundary's own velocities and volumes.
    pub fn new(neighbors: &'a Neighborhood, velocities: &'a [Vec3], boundary: &'a Boundary, rest_volume: Real) -> Self {
        Self {
            neighbors,
            velocities,
            boundary_velocities: &boundary.velocities,
            boundary_volumes: &boundary.volumes,
            rest_volume,
        }
    }

    /// `(d/dt)(rho_i / rho0) = sum_j V0 (v_i - v_j) . ∇W_ij + sum_b V_b (v_i - v_b) . ∇W_ib`
    /// (1/s): positive when particle `i` is being compressed. It is the time derivative of the
    /// summation density of Eq. (4) of Ye et al. divided by rho0, exactly.
    #[inline]
    pub fn at(&self, i: usize) -> Real {
        let nb = self.neighbors;
        let v = self.velocities;
        let vi = v[i];
        let r = nb.fluid.range(i);
        let (idx, grad) = (&nb.fluid.indices[r.clone()], &nb.fluid.gradients[r]);
        let fluid = pair_sum(idx, grad, 0.0, |j, g| (vi - v[j]).dot(g));
        self.rest_volume * fluid + self.boundary_term(i)
    }

    /// The boundary part of [`DensityRate::at`], `sum_b V_b (v_i - v_b) . ∇W_ib` (1/s): the
    /// solves that measure the fluid part inside a pass of their own add this.
    #[inline]
    pub fn boundary_term(&self, i: usize) -> Real {
        let nb = self.neighbors;
        let vi = self.velocities[i];
        let mut solid: Real = 0.0;
        let r = nb.boundary.range(i);
        for (&b, g) in nb.boundary.indices[r.clone()].iter().zip(&nb.boundary.gradients[r]) {
            let b = b as usize;
            solid += self.boundary_volumes[b] * (vi - self.boundary_velocities[b]).dot(g);
        }
        solid
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{lattice, settled_spacing};
    use sph_core::operators::compute_densities;

    /// The rate is the derivative of the summation density: a finite difference of the
    /// density along a small displacement matches it.
    #[test]
    fn rate_is_the_derivative_of_the_summation_density() {
        let (mut fluid, boundary, nb, kernel) = lattice(6, 6, 6, settled_spacing(0.01), true);
        let rho0 = fluid.rest_density();
        let velocities: Vec<Vec3> = fluid
            .positions
            .iter()
            .map(|x| Vec3::new((7.0 * x.y).sin(), -0.5 * x.x + 0.3, (5.0 * x.z).cos() - 0.8) * 0.1)
            .collect();
        let rate = DensityRate::new(&nb, &velocities, &boundary, fluid.rest_volume());
        let rates: Vec<Real> = (0..fluid.len()).map(|i| rate.at(i)).collect();
        // Central difference of the summation density along +-eps v.
        let eps: Real = 1.0e-3;
        let start = fluid.positions.clone();
        let mut density_at = |sign: Real| {
            for ((x, x0), v) in fluid.positions.iter_mut().zip(&start).zip(&velocities) {
                *x = x0 + v * (sign * eps);
            }
            let mut moved = sph_core::Neighborhood::new();
            moved.update(&fluid.positions, &boundary.positions, &kernel);
            compute_densities(&mut fluid, &boundary, &moved, kernel.w_zero());
            fluid.densities.clone()
        };
        let plus = density_at(1.0);
        let minus = density_at(-1.0);
        for i in 0..rates.len() {
            let fd = (plus[i] - minus[i]) / (2.0 * rho0 * eps);
            assert!(
                (fd - rates[i]).abs() < 2e-2 * rates[i].abs().max(0.05),
                "particle {i}: finite difference {fd}, rate {}",
                rates[i]
            );
        }
    }
}
