//! Akinci boundary volumes, and adding a sampled body to a `Boundary`.

use crate::motion::RigidMotion;
use rayon::prelude::*;
use sph_core::grid::UniformGrid;
use sph_core::{Boundary, CubicSpline, Real, Vec3};

/// The Akinci volume of each particle of one body: `V_b = 1 / sum_k W(x_b - x_k)` over the
/// particles of the same body, self included (Akinci et al. 2012, Eq. 4; docs/methods.md
/// section 3). Computed once per body: rigid motion leaves it unchanged.
pub fn akinci_volumes(points: &[Vec3], kernel: &CubicSpline) -> Vec<Real> {
    let h = kernel.support_radius();
    let h2 = h * h;
    let mut grid = UniformGrid::default();
    grid.build(points, h);
    points
        .par_iter()
        .map(|xb| {
            let mut sum = 0.0;
            grid.for_each_candidate(grid.raw_coords(xb), |k| {
                let d = xb - points[k as usize];
                let r2 = d.norm_squared();
                if r2 < h2 {
                    sum += kernel.w_of_distance(r2.sqrt());
                }
            });
            // The self term W(0) > 0 is always in the sum.
            1.0 / sum
        })
        .collect()
}

/// Adds a body sampled at `world_points` (its pose at t = 0) moving with `motion` to the
/// boundary, computing its Akinci volumes. The body frame's origin is the motion's centre.
pub fn add_rigid_body(
    boundary: &mut Boundary,
    name: impl Into<String>,
    world_points: Vec<Vec3>,
    kernel: &CubicSpline,
    motion: RigidMotion,
) {
    let volumes = akinci_volumes(&world_points, kernel);
    let rest: Vec<Vec3> = world_points.iter().map(|p| p - motion.center_m).collect();
    boundary.add_body(name, rest, volumes, Box::new(motion), 0.0);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::sample_box_container;
    use sph_core::operators::compute_densities;
    use sph_core::{Fluid, Neighborhood};

    /// A fluid lattice filling `y >= d` above a flat wall at `y = 0`, and the density of its
    /// first layer compared with the bulk. The fluid's rest volume is `d^3`, so that its bulk
    /// reads rho0 like the wall (with the default `0.8 d^3` the fluid's share of the sum is
    /// scaled by 0.8 while the wall's is not, and the first layer reads 12 % above the bulk).
    #[test]
    fn flat_wall_gives_bulk_density_one_spacing_above() {
        let r: Real = 0.01;
        let d = 2.0 * r;
        let kernel = CubicSpline::for_particle_radius(r);
        let n = 16;
        // A wall of one layer, wider than the fluid so that the probes see a full plane.
        let wall: Vec<Vec3> = (0..n + 8)
            .flat_map(|i| (0..n + 8).map(move |k| Vec3::new((i as Real - 4.0) * d, 0.0, (k as Real - 4.0) * d)))
            .collect();
        let mut boundary = Boundary::new();
        add_rigid_body(&mut boundary, "wall", wall, &kernel, RigidMotion::fixed());
        let mut fluid = Fluid::with_rest_volume(r, 1000.0, d * d * d);
        for i in 0..n {
            for j in 1..=10 {
                for k in 0..n {
                    fluid.push(Vec3::new(i as Real * d, j as Real * d, k as Real * d), Vec3::zeros());
                }
            }
        }
        let mut nb = Neighborhood::new();
        nb.update(&fluid.positions, &boundary.positions, &kernel);
        compute_densities(&mut fluid, &boundary, &nb, kernel.w_zero());
        let centre = |p: &Vec3| (4.0..=11.0).contains(&(p.x / d)) && (4.0..=11.0).contains(&(p.z / d));
        let bulk: Vec<Real> = (0..fluid.len())
            .filter(|&i| centre(&fluid.positions[i]) && (fluid.positions[i].y / d - 5.0).abs() < 0.1)
            .map(|i| fluid.densities[i])
            .collect();
        let first: Vec<Real> = (0..fluid.len())
            .filter(|&i| centre(&fluid.positions[i]) && (fluid.positions[i].y / d - 1.0).abs() < 0.1)
            .map(|i| fluid.densities[i])
            .collect();
        let bulk_mean = bulk.iter().sum::<Real>() / bulk.len() as Real;
        assert!((bulk_mean / 1000.0 - 1.0).abs() < 0.01, "bulk {bulk_mean}");
        for &rho in &first {
            assert!(
                (rho - bulk_mean).abs() < 0.1 * bulk_mean,
                "first layer {rho} vs bulk {bulk_mean}"
            );
        }
        // The wall really contributes: without it the first layer reads 15 % low, outside the band.
        let mut alone = fluid.clone();
        let empty = Boundary::new();
        nb.update(&alone.positions, &empty.positions, &kernel);
        compute_densities(&mut alone, &empty, &nb, kernel.w_zero());
        let i = (0..alone.len())
            .find(|&i| centre(&alone.positions[i]) && (alone.positions[i].y / d - 1.0).abs() < 0.1)
            .unwrap();
        assert!(alone.densities[i] < 0.9 * bulk_mean, "{}", alone.densities[i]);
    }

    #[test]
    fn volumes_are_invariant_under_rigid_motion() {
        let r: Real = 0.02;
        let kernel = CubicSpline::for_particle_radius(r);
        let pts = sample_box_container(Vec3::zeros(), Vec3::new(0.4, 0.3, 0.2), 2.0 * r, 2, true);
        let motion = RigidMotion {
            center_m: Vec3::new(0.2, 0.1, 0.1),
            angular_velocity_rad_s: Vec3::new(0.3, 1.0, -0.5),
            linear_velocity_m_s: Vec3::new(0.5, 0.0, 0.1),
        };
        let mut boundary = Boundary::new();
        add_rigid_body(&mut boundary, "box", pts, &kernel, motion);
        boundary.update(0.7);
        let moved = akinci_volumes(&boundary.positions, &kernel);
        for (a, b) in boundary.volumes.iter().zip(&moved) {
            assert!((a - b).abs() <= 1e-4 * a, "{a} vs {b}");
        }
    }
}
