//! Non-pressure accelerations: gravity and the viscosity of Eq. (8) with its boundary term
//! (methods.md section 1).

use crate::boundary::Boundary;
use crate::fluid::Fluid;
use crate::neighbors::Neighborhood;
use crate::operators::LAPLACIAN_FACTOR;
use crate::real::{Real, Vec3};
use rayon::prelude::*;

/// Sets `fluid.accelerations` to `g + nu (lap v)_i` plus the boundary viscosity
/// `nu_b 2 (D + 2) sum_b (rho0 V_b / rho_i) ((v_i - v_b) . x_ib) / (|x_ib|^2 + 0.01 h^2) grad W_ib`.
pub fn set_non_pressure_accelerations(
    fluid: &mut Fluid,
    boundary: &Boundary,
    nb: &Neighborhood,
    support_radius_m: Real,
    gravity_m_s2: Vec3,
    viscosity_m2_s: Real,
    boundary_viscosity_m2_s: Real,
) {
    let rho0 = fluid.rest_density();
    let eps2 = 0.01 * support_radius_m * support_radius_m;
    let (x, v, rho, vol) = (&fluid.positions, &fluid.velocities, &fluid.densities, &fluid.volumes);
    let (xb, vb, volb) = (&boundary.positions, &boundary.velocities, &boundary.volumes);
    fluid.accelerations.par_iter_mut().enumerate().for_each(|(i, a)| {
        let mut acc = gravity_m_s2;
        if viscosity_m2_s != 0.0 {
            let mut lap = Vec3::zeros();
            for k in nb.fluid.range(i) {
                let j = nb.fluid.indices[k] as usize;
                let xij = x[i] - x[j];
                let vij = v[i] - v[j];
                lap += nb.fluid.gradients[k] * (vol[j] * vij.dot(&xij) / (xij.norm_squared() + eps2));
            }
            acc += lap * (LAPLACIAN_FACTOR * viscosity_m2_s);
        }
        if boundary_viscosity_m2_s != 0.0 {
            let mut lap = Vec3::zeros();
            for k in nb.boundary.range(i) {
                let b = nb.boundary.indices[k] as usize;
                let xib = x[i] - xb[b];
                let vib = v[i] - vb[b];
                lap += nb.boundary.gradients[k]
                    * ((rho0 * volb[b] / rho[i]) * vib.dot(&xib) / (xib.norm_squared() + eps2));
            }
            acc += lap * (LAPLACIAN_FACTOR * boundary_viscosity_m2_s);
        }
        *a = acc;
    });
}
