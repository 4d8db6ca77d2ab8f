//! Non-pressure accelerations: gravity and the viscosity of Eq. (8) with its boundary term
//! (docs/methods.md section 1).

use crate::boundary::Boundary;
use crate::fluid::Fluid;
use crate::neighbors::Neighborhood;
use crate::operators::LAPLACIAN_FACTOR;
use crate::real::{Real, Vec3};
use rayon::prelude::*;

/// Sets `fluid.accelerations` to `g + nu (lap v)_i` plus the boundary viscosity
/// `nu_b 2 (D + 2) sum_b c_b (rho0 V_b / rho_i) ((v_i - v_b) . x_ib) / (|x_ib|^2 + 0.01 h^2) grad W_ib`,
/// with the friction weight `c_b` of each boundary particle ([`Boundary::friction`]: 0 on
/// free-slip walls).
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
    let friction = &boundary.friction;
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
                    * ((friction[b] * rho0 * volb[b] / rho[i]) * vib.dot(&xib) / (xib.norm_squared() + eps2));
            }
            acc += lap * (LAPLACIAN_FACTOR * boundary_viscosity_m2_s);
        }
        *a = acc;
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::StaticMotion;
    use crate::kernel::CubicSpline;
    use crate::operators::compute_densities;

    /// One particle sliding along +x one spacing above a plate, with boundary viscosity only.
    fn sliding_acceleration(friction: Real) -> Vec3 {
        let d: Real = 0.01;
        let kernel = CubicSpline::for_particle_radius(0.5 * d);
        let mut plate = Vec::new();
        for x in -4..=4 {
            for z in -4..=4 {
                plate.push(Vec3::new(x as Real, 0.0, z as Real) * d);
            }
        }
        let mut boundary = Boundary::new();
        let n = plate.len();
        boundary.add_body("plate", plate, vec![d * d * d; n], Box::new(StaticMotion), 0.0);
        boundary.set_body_friction(0, &vec![friction; n]).unwrap();
        let mut fluid = Fluid::new(0.5 * d, 1000.0);
        fluid.push(Vec3::new(0.0, d, 0.0), Vec3::new(1.0, 0.0, 0.0));
        let mut nb = Neighborhood::new();
        nb.update(&fluid.positions, &boundary.positions, &kernel);
        compute_densities(&mut fluid, &boundary, &nb, kernel.w_zero());
        let g = Vec3::new(0.0, -9.81, 0.0);
        set_non_pressure_accelerations(&mut fluid, &boundary, &nb, kernel.support_radius(), g, 0.0, 1e-3);
        fluid.accelerations[0] - g
    }

    #[test]
    fn wall_friction_brakes_sliding_fluid_and_free_slip_walls_do_not() {
        let braked = sliding_acceleration(1.0);
        assert!(braked.x < 0.0, "friction opposes the sliding: {braked:?}");
        assert!(braked.y.abs() < 1e-6 * braked.x.abs() && braked.z.abs() < 1e-6 * braked.x.abs());
        let half = sliding_acceleration(0.5);
        assert!(
            (half.x - 0.5 * braked.x).abs() <= 1e-5 * braked.x.abs(),
            "{half:?} vs {braked:?}"
        );
        assert_eq!(sliding_acceleration(0.0), Vec3::zeros());
    }

    #[test]
    fn bodies_have_friction_unless_told_otherwise() {
        let mut boundary = Boundary::new();
        boundary.add_body("a", vec![Vec3::zeros(); 3], vec![1.0; 3], Box::new(StaticMotion), 0.0);
        assert_eq!(boundary.friction, vec![1.0; 3]);
        assert_eq!(boundary.set_body_friction(0, &[0.0; 2]), None, "wrong length");
        assert_eq!(boundary.set_body_friction(1, &[0.0; 3]), None, "no such body");
        assert_eq!(boundary.set_body_friction(0, &[0.0; 3]), Some(()));
        assert_eq!(boundary.friction, vec![0.0; 3]);
    }
}
